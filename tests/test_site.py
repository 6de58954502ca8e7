"""The documentation site as a reader meets it: built with --strict from the real figures, served
over HTTP and opened in headless Chromium. Every image loads, every Mermaid diagram renders to an
SVG that is not Mermaid's error picture, and no page logs an error to the console. A screenshot of
each page goes to site-screenshots/ for a person to look at."""

from __future__ import annotations

import functools
import re
import subprocess
import sys
import threading
from collections.abc import Iterator
from http.server import SimpleHTTPRequestHandler, ThreadingHTTPServer
from pathlib import Path
from typing import Any

import pytest
from conftest import missing

REPOSITORY = Path(__file__).resolve().parents[1]  # where mkdocs.yml is
SCREENSHOTS = REPOSITORY / "site-screenshots"
CHROMEDRIVER = Path("/usr/bin/chromedriver")  # Debian's chromium-driver, the same build as chromium
# the pages a reader reaches first, and every page that holds a figure or a diagram
PAGES = ["", "gallery/", "results/", "model/", "controller/", "driveability/", "scenarios/", "sweeps/",
         "compare/", "layout/", "reference/modelica/"]
DIAGRAMS = {"controller/": 1, "model/": 2, "layout/": 1}  # the pages' diagram markers; the others have none


@pytest.fixture(scope="session")
def site(fmu, tmp_path_factory) -> Path:
    """The site, built once with --strict; the figures are real runs of the FMU."""
    fmu("DCT.Driveline")
    folder = tmp_path_factory.mktemp("site") / "site"
    # not -q: it drops the warnings that --strict counts, and the build would pass with them
    done = subprocess.run([sys.executable, "-m", "mkdocs", "build", "--strict", "-d", str(folder)],
                          cwd=REPOSITORY, capture_output=True, text=True, timeout=900)
    assert done.returncode == 0, done.stderr[-3000:]
    assert not re.search(r"^WARNING\s+-", done.stderr, re.M), done.stderr[-3000:]
    return folder


class _QuietHandler(SimpleHTTPRequestHandler):
    def log_message(self, format: str, *args: Any) -> None:  # noqa: A002 - the base class's name
        pass


@pytest.fixture(scope="module")
def served(site) -> Iterator[str]:
    """The site's address on a local HTTP server (Mermaid and the search need http, not file:)."""
    server = ThreadingHTTPServer(("127.0.0.1", 0), functools.partial(_QuietHandler, directory=str(site)))
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    yield f"http://127.0.0.1:{server.server_address[1]}/"
    server.shutdown()
    server.server_close()


@pytest.fixture(scope="module")
def browser() -> Iterator[Any]:
    try:
        from selenium import webdriver
        from selenium.webdriver.chrome.service import Service
    except ImportError:
        missing("selenium is not installed", "pip install -e '.[test]'")
    if not CHROMEDRIVER.is_file():
        missing(f"no {CHROMEDRIVER}", "apt-get install chromium chromium-driver")
    options = webdriver.ChromeOptions()
    for argument in ("--headless=new", "--no-sandbox", "--disable-dev-shm-usage", "--window-size=1280,2000"):
        options.add_argument(argument)
    options.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    driver = webdriver.Chrome(service=Service(str(CHROMEDRIVER)), options=options)
    driver.set_page_load_timeout(60)
    yield driver
    driver.quit()


def _nodes(node: dict) -> Iterator[dict]:
    """A DOM tree from the DevTools protocol, every node, shadow roots (open or closed) included."""
    yield node
    for child in node.get("children", []) + node.get("shadowRoots", []):
        yield from _nodes(child)


def _attributes(node: dict) -> dict[str, str]:
    flat = node.get("attributes", [])
    return dict(zip(flat[::2], flat[1::2], strict=True))


def diagram_svgs(driver: Any) -> list[dict[str, str] | None]:
    """For each rendered Mermaid host on the page, its SVG's attributes, or None where it has none.
    mkdocs-material draws each diagram into a closed shadow root, which page scripts cannot read:
    the DevTools protocol's pierce can."""
    document = driver.execute_cdp_cmd("DOM.getDocument", {"depth": -1, "pierce": True})["root"]
    found: list[dict[str, str] | None] = []
    for node in _nodes(document):
        if node.get("nodeName") == "DIV" and "mermaid" in _attributes(node).get("class", "").split():
            svgs = [n for root in node.get("shadowRoots", []) for n in _nodes(root) if n.get("nodeName") == "svg"]
            found.append(_attributes(svgs[0]) if svgs else None)
    return found


def _settled(driver: Any) -> bool:
    # material replaces each <pre class="mermaid"> by its drawing's host once Mermaid has drawn it
    return bool(driver.execute_script(
        "return document.readyState === 'complete' && document.querySelectorAll('pre.mermaid').length === 0"
        " && Array.from(document.images).every(i => i.complete)"))


@pytest.mark.parametrize("page", PAGES)
def test_the_page_shows_its_images_and_diagrams_without_console_errors(site, browser, served, page):
    from selenium.webdriver.support.ui import WebDriverWait

    fenced = len(re.findall(r'<pre class="mermaid"', (site / page / "index.html").read_text()))
    assert fenced == DIAGRAMS.get(page, 0), f"{page}: {fenced} Mermaid diagrams in the page"
    browser.get_log("browser")  # what earlier pages logged is theirs
    browser.get(served + page)
    try:
        WebDriverWait(browser, 30, poll_frequency=0.2).until(_settled)
    except Exception:  # the assertions below say what did not settle
        pass
    SCREENSHOTS.mkdir(exist_ok=True)
    browser.save_screenshot(str(SCREENSHOTS / f"{page.strip('/').replace('/', '-') or 'index'}.png"))

    broken = browser.execute_script(
        "return Array.from(document.images).filter(i => !i.complete || i.naturalWidth === 0).map(i => i.src)")
    assert not broken, f"{page}: images that do not load: {broken}"
    undrawn = browser.execute_script("return document.querySelectorAll('pre.mermaid').length")
    assert undrawn == 0, f"{page}: {undrawn} of {fenced} Mermaid diagrams never drew"
    svgs = diagram_svgs(browser)
    assert len(svgs) == fenced, f"{page}: {fenced} diagrams in the page, {len(svgs)} drawn"
    for number, svg in enumerate(svgs):
        assert svg is not None, f"{page}: diagram {number} has no SVG"
        assert svg.get("aria-roledescription") != "error", f"{page}: diagram {number} is Mermaid's syntax error"
    errors = [entry["message"] for entry in browser.get_log("browser") if entry["level"] == "SEVERE"]
    assert not errors, f"{page}: console errors: {errors}"


def test_the_site_holds_its_generated_pages(site):
    assert (site / "reference" / "formats" / "index.html").is_file()
    assert "dct_cosim.cosim.master.run" in (site / "api" / "index.html").read_text()
    # the first page is the README's text, its links into the site
    first = (site / "index.html").read_text()
    assert "Two commands on a fresh machine" in first and 'href="ci/"' in first and 'href="docs/' not in first
    gallery = (site / "gallery" / "index.html").read_text()
    assert gallery.count("<img") >= 9, "the gallery shows every figure"
