"""The site's mkdocs hook (mkdocs.yml): before a build, the generated pages (the file formats, the
Modelica library, the first page from the README), the figures made from real runs
(`gallery.FIGURES`, cached) and Mermaid's script; in each page, its markers filled in:

- `<!-- figure: NAME -->` a figure with the commands that made it; `<!-- figures -->` all of them;
- `<!-- diagram: controller -->`, `<!-- diagram: driveline DCT.Driveline -->`, `<!-- diagram: house -->`;
- `<!-- table: phases -->`, `<!-- table: components DCT.Driveline -->`.

A marker that names nothing fails the build, naming the page and the marker."""

from __future__ import annotations

import base64
import hashlib
import io
import posixpath
import re
import sys
import tarfile
import time
import urllib.request
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any

from mkdocs.exceptions import PluginError

from dct_cosim.docsite import diagrams, gallery
from dct_cosim.docsite.reference import index_page, write_pages, write_text
from dct_cosim.resources import BUILD_DIR

FIGURES_FOLDER = "figures"            # in docs/, made by the build (not committed)
MERMAID_SCRIPT = "assets/mermaid.min.js"  # in docs/, made by the build
# Mermaid from the npm registry, pinned and checked: the site renders its diagrams with no CDN
MERMAID_VERSION = "11.17.2"  # the major version mkdocs-material 9.8 drives
MERMAID_TARBALL = f"https://registry.npmjs.org/mermaid/-/mermaid-{MERMAID_VERSION}.tgz"
MERMAID_INTEGRITY = "sha512-V6K3C8EBdEsPFZXSKMJe6ppQOENxuHARr9GvHX4hh47lAbhMRD9qf4oEK7LoaRQxULMa80/qt5gHO73aCleBBg=="
MARKER = re.compile(r"<!--\s*(figures|figure|diagram|table)\b:?\s*([\w.]*)\s*([\w.]*)\s*-->")

_made: dict[str, Path] = {}  # each figure's folder, for the pages' markers


class SiteError(PluginError):
    """What the site cannot be built without; the message says what and where (mkdocs prints it
    as the build's error, without a traceback)."""


def mermaid_script() -> bytes:
    """mermaid.min.js of the pinned release, from the cache or the npm registry, checked against
    the registry's integrity digest."""
    cached = BUILD_DIR / "site-assets" / f"mermaid-{MERMAID_VERSION}.min.js"
    if cached.is_file():
        return cached.read_bytes()
    try:
        with urllib.request.urlopen(MERMAID_TARBALL, timeout=120) as response:
            tarball = response.read()
    except OSError as error:
        raise SiteError(f"{MERMAID_TARBALL}: cannot fetch Mermaid {MERMAID_VERSION} for the site's diagrams "
                        f"({error}); the site needs the npm registry once, then keeps it in {cached.parent}") from error
    algorithm, expected = MERMAID_INTEGRITY.split("-", 1)
    if base64.b64encode(hashlib.new(algorithm, tarball).digest()).decode() != expected:
        raise SiteError(f"{MERMAID_TARBALL}: its {algorithm} is not the pinned {MERMAID_INTEGRITY}")
    with tarfile.open(fileobj=io.BytesIO(tarball)) as archive:
        member = archive.extractfile("package/dist/mermaid.min.js")
        if member is None:  # pragma: no cover - the release's layout
            raise SiteError(f"{MERMAID_TARBALL}: no package/dist/mermaid.min.js")
        script = member.read()
    cached.parent.mkdir(parents=True, exist_ok=True)
    partial = cached.with_suffix(".partial")
    partial.write_bytes(script)
    partial.replace(cached)
    return script


def make_figures(docs: Path, workers: int = 2) -> dict[str, tuple[Path, bool]]:
    """Every figure, from the cache or made now (two at a time: each is a process), its images
    copied into docs/figures; each figure's folder and whether it was made now."""
    inputs = gallery.inputs_digest()
    with ThreadPoolExecutor(workers) as pool:
        made = dict(zip((f.name for f in gallery.FIGURES),
                        pool.map(lambda figure: gallery.make_figure(figure, inputs), gallery.FIGURES), strict=True))
    for figure in gallery.FIGURES:
        gallery.copy_images(figure, made[figure.name][0], docs / FIGURES_FOLDER / figure.name)
    return made


def on_pre_build(config: Any, **kwargs: object) -> None:
    """The generated pages, figures and script, before every build."""
    docs = Path(config["docs_dir"])
    write_pages(docs / "reference")
    write_text(docs / "index.md", index_page(Path(config["config_file_path"]).parent / "README.md"))
    script = docs / MERMAID_SCRIPT
    script.parent.mkdir(parents=True, exist_ok=True)
    content = mermaid_script()
    if not script.is_file() or script.read_bytes() != content:
        script.write_bytes(content)
    start = time.perf_counter()
    made = make_figures(docs)
    fresh = [name for name, (_, now) in made.items() if now]
    print(f"dct-cosim site: {len(made)} figures, {len(fresh)} made now ({', '.join(fresh) or 'all cached'}) "
          f"in {time.perf_counter() - start:.1f} s", file=sys.stderr)
    _made.clear()
    _made.update({name: folder for name, (folder, _) in made.items()})


def _fence(text: str) -> str:
    return f"```mermaid\n{text}\n```"


def _figure(name: str, page_uri: str) -> str:
    figure = gallery.figure_named(name)
    images = posixpath.relpath(f"{FIGURES_FOLDER}/{name}", posixpath.dirname(page_uri) or ".")
    return gallery.figure_markdown(figure, _made[name], images)


def expand(kind: str, name: str, argument: str, page_uri: str) -> str:
    """What a marker stands for, in the page `page_uri` (the markers' forms: the module's text)."""
    if kind == "figure":
        return _figure(name, page_uri)
    if kind == "figures":
        return "\n".join(f"## {gallery.figure_named(f.name).title}\n\n{_figure(f.name, page_uri)}"
                         for f in gallery.FIGURES)
    if kind == "diagram" and name == "controller":
        return _fence(diagrams.controller_diagram())
    if kind == "diagram" and name == "driveline" and argument:
        return _fence(diagrams.driveline_diagram(argument))
    if kind == "diagram" and name == "house":
        return _fence(diagrams.house_diagram())
    if kind == "table" and name == "phases":
        return diagrams.controller_phases_table()
    if kind == "table" and name == "components" and argument:
        return diagrams.components_table(argument)
    raise KeyError(f"no {kind} {' '.join(filter(None, (name, argument)))!r}")


def on_page_markdown(markdown: str, page: Any, **kwargs: object) -> str:
    """Each page's markers filled in."""
    uri = page.file.src_uri

    def replace(match: re.Match) -> str:
        try:
            return expand(match.group(1), match.group(2), match.group(3), uri)
        except (KeyError, FileNotFoundError, ValueError) as error:
            reason = error.args[0] if isinstance(error, KeyError) and error.args else error  # str() would quote it
            raise SiteError(f"docs/{uri}: {match.group(0)}: {reason}") from error

    return MARKER.sub(replace, markdown)
