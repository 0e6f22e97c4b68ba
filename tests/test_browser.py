"""The report site in a real browser (Debian's chromium driven by Playwright), at 1280×800 and 390×844.

On a site built from a throw-away project, and on the committed ``report/`` when present, each page is
opened from a copy of the site folder alone (so a link outside it fails) and checked: every resource is a file
of the site, every internal link resolves to one and, with a fragment, to an element of it (links to the web
are allowed); every image loads; the page does not overflow horizontally; every verdict chip can be scrolled
into view and shows its whole text. Screenshots go to ``build/browser/``. Without chromium the test skips,
except under ``CI=true``, where that is a failure.
"""

from __future__ import annotations

import os
import shutil
from pathlib import Path
from urllib.parse import unquote, urlsplit

import pytest
from playwright.sync_api import sync_playwright
from test_report import GOOD, NEW_SCHEMA

from pglab import report

REPO = Path(__file__).resolve().parents[1]
SHOTS = REPO / "build" / "browser"
CHROMIUM = Path(shutil.which("chromium") or "/usr/bin/chromium")
VIEWPORTS = {"1280": {"width": 1280, "height": 800}, "390": {"width": 390, "height": 844}}
VERDICTS = set(report.REPRODUCTION_VERDICTS) | set(report.CHECK_VERDICTS)

AUDIT_JS = """() => {
  const root = document.documentElement;
  const resources = [...document.querySelectorAll('[src], link[href]')].map(
    el => el.getAttribute('src') ?? el.getAttribute('href'));
  const links = [...document.querySelectorAll('a[href], link[href], [src]')].map(el => el.href || el.src)
    .filter(url => !/^(https?|mailto):/.test(url));  // hyperlinks to the web are fine, resources are not
  const images = [...document.images].map(img => ({src: img.getAttribute('src'),
    ok: img.complete && img.naturalWidth > 0}));
  const chips = [...document.querySelectorAll('.chip')].map(chip => {
    chip.scrollIntoView({block: 'center', inline: 'center'});
    const box = chip.getBoundingClientRect();
    const hit = document.elementFromPoint(box.left + box.width / 2, box.top + box.height / 2);
    return {text: chip.textContent.trim(), inClaims: !!chip.closest('table.claims'),
      shown: chip.checkVisibility() && box.width > 0 && box.height > 0 && box.left >= 0
        && box.right <= window.innerWidth && chip.scrollWidth <= chip.clientWidth + 1
        && !!hit && chip.contains(hit)};
  });
  window.scrollTo(0, 0);
  return {resources, links, images, chips, ids: [...document.querySelectorAll('[id]')].map(e => e.id),
    scrollWidth: root.scrollWidth, clientWidth: root.clientWidth};
}"""


@pytest.fixture(scope="module")
def browser():
    if not CHROMIUM.is_file():
        message = f"Debian's chromium is not installed ({CHROMIUM}); `apt-get install -y chromium`"
        if os.environ.get("CI") == "true":
            pytest.fail(f"{message} (CI=true: the browser test must run)")
        pytest.skip(message)
    with sync_playwright() as playwright:
        browser = playwright.chromium.launch(executable_path=str(CHROMIUM), args=["--no-sandbox"])
        yield browser
        browser.close()


def audit_site(browser, site: Path, label: str, expected_claims: int) -> None:
    """Open every page of ``site`` at both widths and assert the checks of the module docstring;
    ``expected_claims`` is how many verdict chips the claims tables must hold (one per claim)."""
    assert (site / "index.html").is_file(), f"{site} has no index.html"
    pages = sorted(site.glob("*.html"))
    SHOTS.mkdir(parents=True, exist_ok=True)
    problems = []
    for width, viewport in VIEWPORTS.items():
        context = browser.new_context(viewport=viewport)
        page = context.new_page()
        ids: dict[Path, set[str]] = {}
        fragments: list[tuple[Path, str, str]] = []
        claim_chips = 0
        for html in pages:
            page.goto(html.as_uri(), wait_until="load")
            shot = SHOTS / f"{label}-{html.stem}-{width}.png"
            page.screenshot(path=shot, full_page=html.name == "index.html")  # before the audit scrolls
            found = page.evaluate(AUDIT_JS)
            ids[html] = set(found["ids"])
            where = f"{label} {html.name} at {width} px"
            if found["scrollWidth"] > found["clientWidth"]:
                problems.append(
                    f"{where}: page overflows ({found['scrollWidth']} > {found['clientWidth']} px)"
                )
            problems += [
                f"{where}: image {img['src']} did not load" for img in found["images"] if not img["ok"]
            ]
            problems += [f"{where}: external resource {ref}" for ref in found["resources"] if "//" in ref]
            for chip in found["chips"]:
                if chip["text"].lstrip("0123456789 ") not in VERDICTS:
                    problems.append(f"{where}: chip {chip['text']!r} names no verdict")
                elif not chip["shown"]:
                    problems.append(f"{where}: verdict chip {chip['text']!r} is not fully visible")
                claim_chips += chip["inClaims"]
            for link in found["links"]:
                target, fragment, problem = _resolve(link, site)
                if problem:
                    problems.append(f"{where}: {problem}")
                elif fragment:
                    fragments.append((target, fragment, where))
        for target, fragment, where in fragments:
            if target not in ids:
                page.goto(target.as_uri(), wait_until="load")
                ids[target] = set(
                    page.evaluate("() => [...document.querySelectorAll('[id]')].map(e => e.id)")
                )
            if not {fragment, unquote(fragment)} & ids[target]:  # raw, then decoded, as browsers match
                problems.append(f"{where}: link #{fragment} to {target.name} has no element")
        if claim_chips != expected_claims:
            problems.append(
                f"{label} at {width} px: {claim_chips} verdict chips in claims tables, expected {expected_claims}"
            )
        context.close()
    assert not problems, "\n".join(problems)


def _resolve(link: str, site: Path) -> tuple[Path | None, str, str]:
    """A resolved link's file and fragment, or the reason it does not resolve inside ``site``."""
    parts = urlsplit(link)
    target = Path(unquote(parts.path))
    if parts.scheme != "file":
        return None, "", f"link {link} leaves the site"
    if not target.resolve().is_relative_to(site.resolve()):
        return None, "", f"link {link} points outside the site folder"
    if not target.is_file():
        return None, "", f"link {link} points to a missing file"
    return target, parts.fragment, ""


def _copy(site: Path, tmp_path: Path) -> Path:
    """The site folder alone, elsewhere: what publishing ``report/`` as is gives."""
    copy = tmp_path / "published"
    shutil.copytree(site, copy)
    return copy


def test_site_from_a_throwaway_project_in_chromium(browser, tmp_path, monkeypatch):
    project = tmp_path / "project"
    (project / "labs").mkdir(parents=True)
    (project / "labs" / "good.py").write_text(GOOD)
    (project / "labs" / "long_claims.py").write_text(LONG)
    (project / "labs" / "new_schema.py").write_text(NEW_SCHEMA)
    monkeypatch.setenv("PGLAB_ROOT", str(project))
    assert report.build("default", quiet=True) == 0
    audit_site(browser, _copy(project / "report", tmp_path), "throwaway", expected_claims=1 + 30 + 3)


@pytest.mark.skipif(
    not (REPO / "report" / report.MANIFEST).is_file(), reason="no committed site (report/manifest.json)"
)
def test_committed_report_in_chromium(browser, tmp_path):
    site = _copy(REPO / "report", tmp_path)
    claims = sum(len(report.read_claim_records(path)) for path in (REPO / "figures").glob("*/claims.json"))
    audit_site(browser, site, "committed", expected_claims=claims)


LONG = (
    GOOD.replace("# # A good notebook", "# # Thirty long claims")
    .replace(
        'claims = Claims("good")',
        'claims = Claims("long_claims")',
    )
    .replace('figure_dir("good")', 'figure_dir("long_claims")')
    .replace(
        'claims.check("n",',
        "for i in range(29):\n"
        '    claims.check(f"a_rather_long_claim_identifier_{i}", source="a source document, Sec. 3.4, Figs. 1–2",\n'
        '                 statement="a long statement " * 12, expected="within ±5% of the value in the table " * 2,\n'
        '                 measured={"alpha": [0.123456, 1.5, 2.25], "beta": "x" * 60}, holds=i % 3 != 0)\n'
        'claims.check("n",',
    )
)
