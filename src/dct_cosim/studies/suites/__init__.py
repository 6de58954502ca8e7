"""CI comparison suites: a team's scenarios held to stored baselines (docs/ci.md). `file` reads a
suite, `runs` runs its cases and stores them as baselines, `check` judges each case against its
baseline, `report` writes what CI systems show (JUnit XML, Markdown and HTML pages, plots)."""
