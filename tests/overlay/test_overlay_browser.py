"""The overlay page in a real headless Chromium, fed WIND_COV over real UDP.

Checks: the page loads with no console error and nothing fetched from outside windd; the
numbers shown equal the WIND_COV values sent at the displayed precision, in m/s, km/h and
kn, also on tablet and phone screens (no horizontal overflow); the arrow on
screen points the way the wind comes from and follows a change; NaN shows INVALID; NO DATA
appears within 3 s of the stream stopping (and not before the 2 s threshold). A screenshot
is saved under pytest's tmp dir (path printed), and copied to ``$WINDD_OVERLAY_SCREENSHOT``
when set.

Needs Debian's ``chromium`` and ``chromium-driver`` (/usr/bin/chromium, chromedriver) and
the ``selenium`` package; skips, saying which is missing, without them.
"""

from __future__ import annotations

import math
import os
import shutil
import tempfile
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

from tests.overlay.harness import RunningOverlay, WindCovStream, f32

CHROMIUM = os.environ.get("WINDD_CHROMIUM", "/usr/bin/chromium")
CHROMEDRIVER = shutil.which("chromedriver") or "/usr/lib/chromium/chromedriver"
UNITS = {"m/s": (1.0, 1, 2), "km/h": (3.6, 1, 1), "kn": (3600 / 1852, 1, 2)}
CARDINALS = ["N", "NNE", "NE", "ENE", "E", "ESE", "SE", "SSE",
             "S", "SSW", "SW", "WSW", "W", "WNW", "NW", "NNW"]

selenium = pytest.importorskip("selenium", reason="selenium (PyPI) is not installed")
if not Path(CHROMIUM).exists() or not Path(CHROMEDRIVER).exists():
    pytest.skip(f"headless Chromium needs {CHROMIUM} and chromedriver (Debian packages "
                "chromium and chromium-driver)", allow_module_level=True)

from selenium import webdriver  # noqa: E402
from selenium.webdriver.chrome.service import Service  # noqa: E402
from selenium.webdriver.common.by import By  # noqa: E402
from selenium.webdriver.support.ui import WebDriverWait  # noqa: E402

pytestmark = pytest.mark.timeout(360)


@pytest.fixture()
def chain() -> Iterator[tuple[RunningOverlay, WindCovStream]]:
    ov = RunningOverlay()
    tx = WindCovStream(ov.udp_port, hz=10.0)
    try:
        yield ov, tx
    finally:
        tx.close()
        ov.close()


@pytest.fixture()
def browser() -> Iterator[Any]:
    profile = tempfile.mkdtemp(prefix="windd-chromium-")
    opts = webdriver.ChromeOptions()
    opts.binary_location = CHROMIUM
    for a in ("--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
              "--disable-component-update", "--disable-sync", "--no-first-run",
              "--disable-dev-shm-usage", f"--user-data-dir={profile}", "--window-size=1280,960"):
        opts.add_argument(a)
    opts.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    driver = webdriver.Chrome(service=Service(executable_path=CHROMEDRIVER), options=opts)
    try:
        yield driver
    finally:
        driver.quit()
        shutil.rmtree(profile, ignore_errors=True)


def expected(wind: tuple[float, float, float], sh: float, sv: float, unit: str
             ) -> dict[str, str]:
    """What the page must show for a WIND_COV carrying these values (float32 on the wire)."""
    n, e, d = (f32(v) for v in wind)
    sh, sv = f32(sh), f32(sv)
    f, dp, sdp = UNITS[unit]
    speed = math.hypot(n, e)
    direction = math.degrees(math.atan2(-e, -n)) % 360.0
    up = -d
    vtext = f"{abs(up) * f:.{dp}f}"
    word = "level" if float(vtext) == 0 else ("up" if up > 0 else "down")
    return {"speed-h": f"{speed * f:.{dp}f}", "sigma-h": f"{sh * f:.{sdp}f}",
            "speed-v": vtext, "v-word": word, "sigma-v": f"{sv * f:.{sdp}f}",
            "dir-from": f"{math.floor(direction + 0.5) % 360:03d}°",
            "dir-card": CARDINALS[math.floor(direction / 22.5 + 0.5) % 16],
            "_dir": f"{direction:.6f}"}


def shown(driver: Any) -> dict[str, str]:
    ids = ("speed-h", "sigma-h", "speed-v", "v-word", "sigma-v", "dir-from", "dir-card")
    return {i: driver.find_element(By.ID, i).text for i in ids}


def state(driver: Any) -> str:
    return driver.find_element(By.ID, "status").get_attribute("data-state")


def arrow_bearing(driver: Any) -> float:
    """Bearing (deg clockwise from north on screen) from the compass centre to the arrow's
    tail — the side the wind comes from — measured on the rendered page."""
    c = driver.find_element(By.CSS_SELECTOR, "#compass .rose").rect
    t = driver.find_element(By.ID, "arrow-tail").rect
    dx = (t["x"] + t["width"] / 2) - (c["x"] + c["width"] / 2)
    dy = (t["y"] + t["height"] / 2) - (c["y"] + c["height"] / 2)
    return math.degrees(math.atan2(dx, -dy)) % 360.0


def angle_diff(a: float, b: float) -> float:
    return abs((a - b + 180.0) % 360.0 - 180.0)


def wait_for(driver: Any, cond: Any, timeout: float = 5.0, msg: str = "") -> Any:
    return WebDriverWait(driver, timeout, poll_frequency=0.05).until(lambda d: cond(d), msg)


def check_values(driver: Any, value: tuple[Any, float, float], unit: str) -> None:
    want = expected(*value, unit)
    dir_want = float(want.pop("_dir"))
    wait_for(driver, lambda d: shown(d) == want, 5.0,
             f"page shows {shown(driver)}, expected {want} ({unit})")
    assert angle_diff(arrow_bearing(driver), dir_want) < 2.0, (arrow_bearing(driver), dir_want)


def test_overlay_page_in_chromium(chain: tuple[RunningOverlay, WindCovStream], browser: Any,
                                  tmp_path: Path) -> None:
    ov, tx = chain
    driver = browser
    driver.get(ov.url)
    assert "windd" in driver.title
    wait_for(driver, lambda d: state(d) == "waiting", 5.0, "page did not connect")
    assert driver.find_element(By.ID, "status").text == "NO DATA"

    # wind towards south-east and down: from the north-west (~ 309°), air moving down
    a = ((-2.71, 3.33, 0.62), 0.337, 0.214)
    tx.set(*a)
    wait_for(driver, lambda d: state(d) == "ok", 5.0, "no LIVE state")
    check_values(driver, a, "m/s")
    for unit in ("km/h", "kn", "m/s"):
        driver.find_element(By.CSS_SELECTOR, f'#units button[data-unit="{unit}"]').click()
        check_values(driver, a, unit)

    # a tablet held upright, and a phone: nothing wider than the screen, same numbers;
    # the phone gets one column
    for width, height in ((768, 1024), (412, 915)):
        driver.set_window_size(width, height)
        wait_for(driver, lambda d: d.execute_script(
            "return document.documentElement.scrollWidth <= window.innerWidth"), 3.0,
            f"the page is wider than a {width} px screen")
        check_values(driver, a, "m/s")
    card = driver.find_element(By.ID, "compass-card").rect
    readouts = driver.find_element(By.ID, "readouts").rect
    assert readouts["y"] >= card["y"] + card["height"] - 1, "expected one column on a phone"
    driver.set_window_size(1280, 960)

    # the direction changes: wind from the south-east (~ 147°), air moving up
    b = ((4.07, -2.58, -0.83), 0.512, 0.301)
    tx.set(*b)
    check_values(driver, b, "m/s")
    time.sleep(1.0)  # some history on the chart for the screenshot
    shot = tmp_path / "overlay.png"
    assert driver.save_screenshot(str(shot)) and shot.stat().st_size > 10_000
    print(f"\noverlay screenshot: {shot}")
    if os.environ.get("WINDD_OVERLAY_SCREENSHOT"):
        shutil.copyfile(shot, os.environ["WINDD_OVERLAY_SCREENSHOT"])

    # NaN from the daemon (no valid estimate) ⇒ INVALID, no numbers
    tx.set((math.nan, math.nan, math.nan), math.nan, math.nan)
    wait_for(driver, lambda d: state(d) == "invalid", 3.0, "NaN did not show INVALID")
    assert driver.find_element(By.ID, "status").text == "INVALID"
    assert set(shown(driver).values()) == {"—"}
    assert not driver.find_element(By.ID, "arrow").is_displayed()

    # the stream stops ⇒ NO DATA within 3 s, not before the 2 s threshold
    tx.set(*a)
    check_values(driver, a, "m/s")
    last = tx.pause()
    wait_for(driver, lambda d: state(d) == "stale", 3.5, "NO DATA did not appear")
    elapsed = time.monotonic() - last
    assert 1.5 < elapsed <= 3.0, f"NO DATA after {elapsed:.2f} s"
    assert driver.find_element(By.ID, "status").text == "NO DATA"
    assert set(shown(driver).values()) == {"—"}
    assert driver.find_element(By.ID, "nodata-mark").is_displayed()

    # everything came from windd itself, and the page logged no error
    origin = ov.url.rstrip("/")
    urls = driver.execute_script(
        "return performance.getEntriesByType('resource').map(e => e.name)"
        ".concat([location.href])")
    assert urls and all(u.startswith(origin) for u in urls), urls
    errors = [e for e in driver.get_log("browser") if e["level"] == "SEVERE"]
    assert not errors, errors
