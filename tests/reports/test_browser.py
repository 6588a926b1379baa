"""The generated report in a real browser: headless Chromium (Debian's ``chromium`` package)
driven by playwright's Python client, no browser download.

Where no browser (or no playwright) is installed the test skips with the reason; with
``CI=true`` in the environment it fails instead, so CI cannot pass without having looked.
"""

import os
import shutil
from pathlib import Path

import pytest

CHROMIUM = os.environ.get("ISOBENCH_CHROMIUM") or shutil.which("chromium") or "/usr/bin/chromium"


def _unavailable(reason: str):
    if os.environ.get("CI", "").lower() == "true":
        pytest.fail(f"CI=true but the browser test cannot run: {reason}")
    pytest.skip(reason)


@pytest.fixture(scope="session")
def browser():
    try:
        from playwright.sync_api import Error, sync_playwright
    except ImportError:
        _unavailable("playwright's Python client is not installed (pip install playwright)")
    if not Path(CHROMIUM).is_file():
        _unavailable(f"no Chromium at {CHROMIUM} (apt-get install chromium)")
    with sync_playwright() as p:
        try:
            b = p.chromium.launch(executable_path=CHROMIUM, headless=True,
                                  args=["--no-sandbox", "--disable-gpu"])
        except Error as exc:
            _unavailable(f"Chromium at {CHROMIUM} does not start: {exc}")
        yield b
        b.close()


def test_report_in_chromium(browser, tiny, tmp_path):
    page = browser.new_page(viewport={"width": 1400, "height": 900})
    problems = []
    page.on("console", lambda m: problems.append(f"console {m.type}: {m.text}")
            if m.type in ("error", "warning") else None)
    page.on("pageerror", lambda e: problems.append(f"page error: {e}"))
    page.on("requestfailed", lambda r: problems.append(f"request failed: {r.url}"))
    url = (tiny["out"] / "index.html").resolve().as_uri()
    page.goto(url, wait_until="load")
    images = page.evaluate("""Array.from(document.images).map(i => ({
        src: i.getAttribute('src'), ok: i.complete && i.naturalWidth > 0}))""")
    assert len(images) > 10
    assert [i["src"] for i in images if not i["ok"]] == []
    # the tables and the chart
    assert page.locator("table.metrics tbody tr").count() == len(tiny["results"]["records"]) == 4
    assert page.locator("table.timings tbody tr").count() == 4
    pareto = page.locator("img.pareto")
    assert pareto.count() == 1 and pareto.evaluate("i => i.naturalWidth") > 100
    # sorting: click the ms/frame header twice, the order flips
    head = page.locator("table.metrics th", has_text="ms/frame")
    head.click()
    first = page.locator("table.metrics tbody tr td.label").all_inner_texts()
    head.click()
    second = page.locator("table.metrics tbody tr td.label").all_inner_texts()
    assert second == first[::-1] and sorted(first) == sorted(second)
    # the view switch shows another picture and its colour bar
    page.locator(".viewbar button", has_text="ΔE2000 map").click()
    assert page.locator(".gallery").get_attribute("data-view") == "delta_e"
    assert page.locator(".card img.v-delta_e").first.is_visible()
    assert page.locator(".bar.b-delta_e img").is_visible()
    assert not page.locator(".card img.v-image").first.is_visible()
    page.locator(".viewbar button", has_text="Image").first.click()
    page.evaluate("window.scrollTo(0, 0)")      # the sticky menu stays at the top
    shot = tmp_path / "report.png"
    page.screenshot(path=str(shot), full_page=True)
    assert shot.stat().st_size > 10000
    assert problems == []
    page.close()


def test_performance_section_in_chromium(browser, perf_report, tmp_path):
    """The report with its performance section (perf.json beside it): no console error, every
    picture loads (the four perf charts among them), a perf table sorts, the floors show."""
    page = browser.new_page(viewport={"width": 1400, "height": 900})
    problems = []
    page.on("console", lambda m: problems.append(f"console {m.type}: {m.text}")
            if m.type in ("error", "warning") else None)
    page.on("pageerror", lambda e: problems.append(f"page error: {e}"))
    page.on("requestfailed", lambda r: problems.append(f"request failed: {r.url}"))
    page.goto((perf_report["out"] / "index.html").resolve().as_uri(), wait_until="load")
    images = page.evaluate("""Array.from(document.images).map(i => ({
        src: i.getAttribute('src'), ok: i.complete && i.naturalWidth > 0}))""")
    assert [i["src"] for i in images if not i["ok"]] == []
    charts = page.locator("#performance img.perfchart")
    assert charts.count() == 4
    assert min(charts.evaluate_all("l => l.map(i => i.naturalWidth)")) > 300
    section = page.locator("#performance")
    assert section.is_visible()
    from isobench.reports.perf import floors
    statuses = [f["status"] for f in floors(perf_report["perf"])]
    assert section.locator("ul.floors li").count() == len(statuses) == 5
    for status in ("met", "not met", "not measured"):
        cls = status.replace(" ", "-")
        assert section.locator(f"ul.floors li.{cls}").count() == statuses.count(status)
    # a perf table sorts like the others: by one frame (ms), twice, the order flips
    head = page.locator("#perf-frames th", has_text="one frame")
    head.click()
    column = 5                                  # S, image, method, first, one frame
    first = page.locator(f"#perf-frames tbody tr td:nth-child({column})").all_inner_texts()
    head.click()
    second = page.locator(f"#perf-frames tbody tr td:nth-child({column})").all_inner_texts()
    assert second == first[::-1] and len(first) == len(perf_report["perf"]["frames"])
    page.locator("a[href='#performance']").click()
    shot = tmp_path / "performance.png"
    section.screenshot(path=str(shot))
    assert shot.stat().st_size > 10000
    assert problems == []
    page.close()
