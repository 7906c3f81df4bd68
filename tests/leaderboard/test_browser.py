"""End to end in headless Chromium (selenium): sort by clicking a header, follow an entry link, play the entry's
preview video (its file loads, its duration is the clip's within one frame, its speech decodes), take a screenshot.

Outside CI a missing browser skips this test with its reason; under ``CI=true`` it is a failure, never a skip.
"""

from __future__ import annotations

import os
import shutil
import struct
from pathlib import Path

import pytest

from leaderboard import build_site

from .conftest import write_result

CHROMIUM = "/usr/bin/chromium"
CHROMEDRIVER = "/usr/bin/chromedriver"
FLAGS = ("--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
         "--disable-background-networking", "--disable-component-update", "--disable-sync", "--window-size=1366,900")


def _missing() -> str | None:
    try:
        import selenium  # noqa: F401
    except ImportError:
        return "selenium is not installed"
    for path in (CHROMIUM, CHROMEDRIVER):
        if not (Path(path).is_file() and os.access(path, os.X_OK)):
            return f"{path} is missing (apt-get install chromium chromium-driver)"
    return None


@pytest.fixture
def browser(tmp_path):
    reason = _missing()
    if reason is not None:
        if os.environ.get("CI", "").lower() == "true":
            pytest.fail(f"browser test cannot run under CI=true: {reason}")
        pytest.skip(reason)
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    options = webdriver.ChromeOptions()
    options.binary_location = CHROMIUM
    for flag in FLAGS:
        options.add_argument(flag)
    profile = tmp_path / "chromium-profile"
    profile.mkdir()
    options.add_argument(f"--user-data-dir={profile}")
    driver = webdriver.Chrome(service=Service(executable_path=CHROMEDRIVER), options=options)
    driver.set_page_load_timeout(20)
    try:
        yield driver
    finally:
        driver.quit()
        shutil.rmtree(profile, ignore_errors=True)


def _ranked_order(driver) -> list[str]:
    return [row.get_attribute("data-entry") for row in driver.find_elements("css selector", "tbody.ranked tr")]


def test_sort_follow_link_and_screenshot(browser, tmp_path):
    results = tmp_path / "results"
    write_result(results, "ground-truth", kind="reference", method="Ground truth", values={"fgd": 0.0, "mm": 2.0})
    write_result(results, "alpha", method="Alpha", preview=True, with_video=True, values={"fgd": 2.0, "mm": 1.2})
    write_result(results, "beta", kind="baseline", method="Beta", values={"fgd": 3.0, "mm": 1.8})
    write_result(results, "gamma", method="Gamma", values={"fgd": 4.0, "mm": None, "delta_div": 0.1})
    report = build_site(results, tmp_path / "site")
    assert not report.skipped

    browser.get(report.index.resolve().as_uri())
    assert "leaderboard" in browser.title
    assert _ranked_order(browser) == ["alpha", "beta", "gamma"]  # default: by FGD
    mm = browser.find_element("css selector", 'th[data-key="mm"] button')
    mm.click()  # higher is better: best first, the null last
    assert _ranked_order(browser) == ["beta", "alpha", "gamma"]
    assert browser.find_element("css selector", 'th[data-key="mm"]').get_attribute("aria-sort") == "descending"
    mm.click()  # reversed; null still last
    assert _ranked_order(browser) == ["alpha", "beta", "gamma"]
    browser.find_element("css selector", 'th[data-key="method"] button').click()
    assert _ranked_order(browser) == ["alpha", "beta", "gamma"]
    browser.find_element("css selector", 'th[data-key="fgd"] button').click()
    browser.find_element("css selector", 'th[data-key="fgd"] button').click()
    assert _ranked_order(browser) == ["gamma", "beta", "alpha"]
    rows = browser.find_elements("css selector", "tbody.reference tr")
    assert [r.get_attribute("data-entry") for r in rows] == ["ground-truth"]  # reference rows stay on top

    shot = tmp_path / "index.png"
    browser.execute_script("window.scrollTo(0, 0)")
    assert browser.save_screenshot(str(shot))
    _check_png(shot)

    browser.find_element("link text", "Alpha").click()
    assert browser.current_url.endswith("/entries/alpha.html")
    assert browser.find_element("css selector", "header h1").text == "Alpha"
    assert len(browser.find_elements("css selector", "figure svg")) >= 5
    from selenium.webdriver.support.ui import WebDriverWait

    image = browser.find_element("css selector", ".previews img")
    browser.execute_script("arguments[0].scrollIntoView()", image)
    width = "return arguments[0].complete && arguments[0].naturalWidth;"
    WebDriverWait(browser, 10).until(lambda d: d.execute_script(width, image))
    assert browser.execute_script(width, image) == 32  # the animated WebP was copied; the page's CSP allows it
    _check_video(browser, tmp_path)
    browser.execute_script("window.scrollTo(0, 0)")
    entry_shot = tmp_path / "entry.png"
    assert browser.save_screenshot(str(entry_shot))
    _check_png(entry_shot)
    if os.environ.get("LEADERBOARD_SCREENSHOTS"):
        keep = Path(os.environ["LEADERBOARD_SCREENSHOTS"])
        keep.mkdir(parents=True, exist_ok=True)
        shutil.copy(shot, keep / "index.png")
        shutil.copy(entry_shot, keep / "entry.png")


def _check_video(browser, tmp_path: Path) -> None:
    """The entry page's video loads its file, lasts the clip's frames / fps within one frame, and has speech: the
    file lists an AAC stream and Chromium decodes audio bytes while playing it (muted: no autoplay with sound)."""
    from selenium.webdriver.support.ui import WebDriverWait

    from tests.render.media import streams

    from .conftest import VIDEO_FPS, VIDEO_FRAMES

    video = browser.find_element("css selector", ".previews video")
    assert video.get_attribute("autoplay") is None and video.get_attribute("controls") is not None
    browser.execute_script("arguments[0].scrollIntoView()", video)
    WebDriverWait(browser, 15).until(lambda d: d.execute_script("return arguments[0].readyState >= 1", video))
    duration = browser.execute_script("return arguments[0].duration", video)
    assert abs(duration - VIDEO_FRAMES / VIDEO_FPS) <= 1.0 / VIDEO_FPS, duration
    assert float(video.get_attribute("data-duration")) == VIDEO_FRAMES / VIDEO_FPS
    assert browser.execute_script("return arguments[0].videoWidth", video) == 192  # decoded, not just fetched
    browser.execute_script("arguments[0].muted = true; arguments[0].play()", video)
    WebDriverWait(browser, 15).until(lambda d: d.execute_script("return arguments[0].ended", video))
    assert browser.execute_script("return arguments[0].webkitAudioDecodedByteCount", video) > 0
    src = browser.execute_script("return arguments[0].currentSrc", video)
    assert src.startswith("file://") and src.endswith("/entries/alpha/preview-1.mp4")
    lines, _ = streams(Path(src[len("file://"):]))
    assert any("Audio: aac" in line for line in lines) and any("Video: h264" in line for line in lines)


def _check_png(path: Path) -> None:
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    width, height = struct.unpack(">II", data[16:24])
    assert width >= 800 and height >= 500
    assert len(data) > 20_000  # a rendered page, not a blank canvas
