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


def _watch(page) -> list:
    problems = []
    page.on("console", lambda m: problems.append(f"console {m.type}: {m.text}")
            if m.type in ("error", "warning") else None)
    page.on("pageerror", lambda e: problems.append(f"page error: {e}"))
    page.on("requestfailed", lambda r: problems.append(f"request failed: {r.url}"))
    return problems


def _overlaps(boxes, tol=0.5):
    """Pairs of boxes ``{x, y, width, height}`` that overlap by more than ``tol`` px."""
    out = []
    for i, a in enumerate(boxes):
        for b in boxes[i + 1:]:
            dx = min(a["x"] + a["width"], b["x"] + b["width"]) - max(a["x"], b["x"])
            dy = min(a["y"] + a["height"], b["y"] + b["height"]) - max(a["y"], b["y"])
            if dx > tol and dy > tol:
                out.append((a, b))
    return out


def test_verdict_lightbox_crops_in_chromium(browser, tiny, tmp_path):
    """The verdict table's links resolve, every picture opens full-size in the lightbox, the
    zoom crops show every method of every scene, A/B flips to the reference, a command copies,
    and the top of the report is screenshotted."""
    from isobench.reports.html import slug
    page = browser.new_page(viewport={"width": 1400, "height": 900})
    problems = _watch(page)
    page.goto((tiny["out"] / "index.html").resolve().as_uri(), wait_until="load")
    results = tiny["results"]
    # the verdict: at the top and per scene, every name a link to an element of the page
    top = page.locator("#verdict-all")
    assert top.is_visible()
    claims = top.locator("td.claim").all_inner_texts()
    assert claims[:3] == ["most accurate: geometry", "most accurate: shading / colour",
                          "most accurate: temporal"] and "fastest" in claims
    hrefs = page.locator("a.verdict-link").evaluate_all("l => l.map(a => a.getAttribute('href'))")
    assert len(hrefs) >= 2 * len(claims) - 2
    missing = page.evaluate("""hs => hs.filter(h => !document.getElementById(h.slice(1)))""",
                            hrefs)
    assert missing == []
    for sc in results["scenes"]:
        assert page.locator(f"#verdict-{slug(sc['name'])} tbody tr").count() == len(claims)
    page.locator("#verdict-all a.verdict-link").first.click()
    target = hrefs[0][1:]
    assert page.evaluate("location.hash") == f"#{target}"
    assert page.locator(f"[id='{target}']").is_visible()
    # the own-interpolant tag goes with the name wherever the verdict names such a method
    own = {r["label"] for r in results["records"] if r["judged_by_own_interpolant"]}
    for cell in page.locator("#verdict-all td.who").all():
        names = cell.locator("a.verdict-link").all_inner_texts()
        assert cell.locator(".tag.own").count() == sum(n in own for n in names)
    # every picture opens at its natural size on click (a real click on one, then all)
    page.evaluate("window.scrollTo(0, 0)")
    first = page.locator(".card .pic img.v-image").first
    first.scroll_into_view_if_needed()
    first.click()
    box = page.locator("#lightbox")
    assert box.is_visible()
    assert page.locator("#lightbox-img").get_attribute("src") == first.get_attribute("src")
    box.click()
    assert not box.is_visible()
    bad = page.evaluate("""async () => {
        const bad = [], lb = document.getElementById('lightbox-img');
        const imgs = Array.from(document.querySelectorAll('.pic img, figure.chart img'));
        for (const img of imgs) {
            img.click();
            await new Promise(r => { if (lb.complete) r(); else lb.onload = r; });
            const w = lb.getBoundingClientRect().width;
            if (document.getElementById('lightbox').hidden ||
                lb.getAttribute('src') !== img.getAttribute('src') ||
                Math.abs(w - lb.naturalWidth) > 1) bad.push(img.getAttribute('src'));
            document.getElementById('lightbox').click();
        }
        return [imgs.length, bad]; }""")
    assert bad[0] > 20 and bad[1] == []
    # the zoom crops: the reference and every method of every scene, the window of results.json
    for sc in results["scenes"]:
        strip = page.locator(f"#crops-{slug(sc['name'])}")
        labels = strip.locator(".cropcell .name").all_inner_texts()
        assert labels == ["reference"] + sc["methods"]
        row, col, side = sc["crop"]
        assert strip.get_attribute("data-crop") == f"{row},{col},{side}"
        for img in strip.locator("img.v-image").all():
            assert img.is_visible()
            assert img.evaluate("i => getComputedStyle(i).imageRendering") == "pixelated"
            k = 128 / side
            rect = img.evaluate("i => [i.offsetLeft, i.offsetTop, i.offsetWidth]")
            assert rect == [round(-col * k), round(-row * k), round(sc["size"][0] * k)]
    # A/B: the card shows the reference's picture of the same view, and back
    card = page.locator(".matrixgrid .card:not(.ref)").first
    img = card.locator("img.v-image")
    own_src = img.get_attribute("src")
    card.locator("button.flip").click()
    assert img.get_attribute("src") == page.locator(".card.ref img.v-image").first \
        .get_attribute("src") != own_src
    card.locator("button.flip").click()
    assert img.get_attribute("src") == own_src
    # a command copies on click (the clipboard or its fallback); it is an isobench command
    btn = page.locator("table.metrics button.copy").first
    assert btn.get_attribute("data-cmd").startswith("isobench ")
    btn.click()
    from playwright.sync_api import expect
    expect(btn).to_have_text("copied", timeout=1000)   # the clipboard answers asynchronously
    # the screenshot of the first screen
    page.evaluate("window.scrollTo(0, 0)")
    shot = tmp_path / "report-top.png"
    page.screenshot(path=str(shot))
    assert shot.stat().st_size > 10000
    assert problems == []
    page.close()


def test_chart_labels_do_not_overlap_in_chromium(browser, tiny):
    """Every chart with point labels (the Pareto charts, the trade chart), opened on its own:
    the bounding boxes of its label text elements are pairwise disjoint, and its points have
    hover titles."""
    page = browser.new_page(viewport={"width": 1400, "height": 900})
    charts = sorted((tiny["out"] / "figures").glob("pareto-*.svg")) + \
        [tiny["out"] / "figures" / "trade.svg"]
    assert len(charts) == 1 + len(tiny["results"]["scenes"])
    labelled = {}
    assert len(_overlaps([{"x": 0, "y": 0, "width": 10, "height": 5},      # the check bites
                          {"x": 8, "y": 3, "width": 10, "height": 5}])) == 1
    for chart in charts:
        page.goto(chart.resolve().as_uri(), wait_until="load")
        boxes = page.evaluate("""() => Array.from(document.querySelectorAll(
            'g[id^="point-label"] text')).map(t => {
              const r = t.getBoundingClientRect();
              return {x: r.x, y: r.y, width: r.width, height: r.height,
                      text: t.textContent}; })""")
        assert _overlaps(boxes) == [], chart.name
        assert page.locator("g[id^='hover-'] > title").count() >= 4
        labelled[chart.name] = len(boxes)
    assert labelled["trade.svg"] == len(tiny["results"]["records"])   # one per method
    page.close()
