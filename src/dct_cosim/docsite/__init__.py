"""The documentation site's generated parts: the reference pages (`reference`), the diagrams
drawn from the code (`diagrams`, `house`), the figures made from real runs (`gallery`) and the
mkdocs hook that puts them in the pages (`hook`)."""
