"""The replay page in a real headless Chromium: opened offline, played to a time, its DOM
(car positions and states, riders, waiting counts, clock, delivered) checked against the
simulator, with no console errors; it also saves a screenshot.

Needs Playwright for Python and a Chromium (Debian's ``chromium``; ``EGCS_CHROMIUM``
names another). Skipped when either is missing, unless ``EGCS_BROWSER_TESTS=1`` (as in
CI), which makes their absence a failure.
"""

from __future__ import annotations

import os
import random
import shutil

import pytest
from conftest import T0, drive_sampling, random_choice, snapshot
from test_replay import scripted_day

import egcs
from egcs.render import clock_text
from egcs.replay import trace, write_html
from egcs.sim import Simulator

CHROMIUM = os.environ.get("EGCS_CHROMIUM") or shutil.which("chromium")
REQUIRED = bool(os.environ.get("EGCS_BROWSER_TESTS"))
try:
    from playwright.sync_api import sync_playwright
except ImportError:  # pragma: no cover - depends on the install
    sync_playwright = None

pytestmark = pytest.mark.skipif(
    not REQUIRED and (CHROMIUM is None or sync_playwright is None),
    reason="needs Playwright and Chromium (EGCS_BROWSER_TESTS=1 requires them)",
)

START = 30600.0  # 08:30 on office_4car, for half an hour


def day_config():
    cfg = egcs.load_config("office_4car")
    return cfg.replace({"traffic.start_s": START, "env.end_s": START + 1800.0})


def play_day(times: list[float]) -> tuple[Simulator, list[dict]]:
    """The same day every time: office_4car's seed 5 under seeded random legal actions,
    with snapshots at ``times``."""
    cfg = day_config()
    env = egcs.parallel_env(cfg)
    env.reset(seed=5)
    sim = Simulator(cfg, env.sim.passengers, trace=True)
    return sim, drive_sampling(sim, random_choice(1), times)


@pytest.fixture(scope="module")
def browser():
    assert sync_playwright is not None, "pip install playwright"
    assert CHROMIUM is not None, "apt-get install chromium (or set EGCS_CHROMIUM)"
    with sync_playwright() as p:
        chromium = p.chromium.launch(executable_path=CHROMIUM, args=["--no-sandbox"])
        yield chromium
        chromium.close()


def open_page(browser, path):
    context = browser.new_context(offline=True, viewport={"width": 1000, "height": 700})
    page = context.new_page()
    problems: list[str] = []
    noisy = ("error", "warning")
    page.on("console", lambda m: problems.append(m.text) if m.type in noisy else None)
    page.on("pageerror", lambda e: problems.append(str(e)))
    page.on("request", lambda r: None if r.url.startswith("file://") else problems.append(r.url))
    page.goto(path.as_uri())
    return page, problems


def dom_state(page) -> dict:
    return page.evaluate(
        """() => ({
          t: Number(document.getElementById('clock').dataset.t),
          clock: document.getElementById('clock').textContent,
          cars: [...document.querySelectorAll('.panel .car')].map((c) => ({
            position: Number(c.dataset.position), state: c.dataset.state,
            riders: Number(c.dataset.riders) })),
          halls: [...document.querySelectorAll('.panel .hall')].map((h) => ({
            floor: Number(h.dataset.floor), direction: h.dataset.direction,
            count: Number(h.dataset.count) })),
          delivered: Number(document.querySelector('.panel .metrics').dataset.delivered),
          ended: [...document.querySelectorAll('.panel .metrics')].map((m) => m.dataset.ended),
          // each car box's bottom edge against the bottom of its floor's row, in pixels
          offsets: [...document.querySelectorAll('.panel')].flatMap((panel) => {
            const rows = [...panel.querySelectorAll('.floor')].reverse();  // floor 1 first
            return [...panel.querySelectorAll('.car')].map((c) => {
              const row = rows[Math.round(Number(c.dataset.position)) - 1];
              const frac = Number(c.dataset.position) - Math.round(Number(c.dataset.position));
              return c.getBoundingClientRect().bottom - row.getBoundingClientRect().bottom
                + frac * row.getBoundingClientRect().height;
            });
          }),
        })"""
    )


def check(dom: dict, want: dict) -> None:
    assert dom["clock"] == clock_text(want["t"])
    for car_dom, car in zip(dom["cars"], want["cars"], strict=True):
        assert car_dom["state"] == car["state"]
        assert car_dom["riders"] == car["riders"]
        assert car_dom["position"] == pytest.approx(car["position"], abs=5e-4)
    for hall in dom["halls"]:
        assert hall["count"] == len(want["waits"][hall["direction"]][hall["floor"]]), hall
    assert dom["delivered"] == want["delivered"]
    assert all(abs(px) <= 1.5 for px in dom["offsets"]), dom["offsets"]  # drawn where it is


def test_the_page_plays_offline_and_shows_the_simulators_state(browser, tmp_path):
    rng = random.Random(2)
    times = sorted(rng.uniform(START, START + 1800.0) for _ in range(12))
    sim, states = play_day(times)
    path = write_html([trace(sim, "random", 5)], tmp_path / "day.html")
    page, problems = open_page(browser, path)
    assert dom_state(page)["clock"] == "08:30:00"
    for t, want in zip(times, states, strict=True):  # scrubbing to any instant
        page.evaluate(f"window.egcsReplay.seek({t!r})")
        check(dom_state(page), want)

    # playing: press Play at 1200x, let it run past 08:40, pause, and check where it is
    page.evaluate("window.egcsReplay.seek(30600)")
    page.select_option("#speed", "1200")
    page.click("#play")
    page.wait_for_function("window.egcsReplay.time() > 31200", timeout=20_000)
    page.click("#play")
    assert page.get_attribute("#play", "data-playing") == "false"
    dom = dom_state(page)
    assert 31200 < dom["t"] < START + 1800.0
    _, (at_pause,) = play_day([dom["t"]])
    check(dom, at_pause)
    page.screenshot(path=str(tmp_path / "replay.png"), full_page=True)
    assert (tmp_path / "replay.png").stat().st_size > 10_000
    assert problems == []


def test_days_side_by_side_share_one_clock_and_each_holds_at_its_end(browser, tmp_path):
    """A random half hour on office_4car beside the scripted one-car day that ends at T0 +
    64 s (07:32:44): at 08:00 the scripted panel shows its last state, marked over."""
    sim, (state,) = play_day([START + 900.0])
    short, short_day = scripted_day()
    short_end = snapshot(short)
    path = write_html([trace(sim, "random", 5), short_day], tmp_path / "two.html")
    page, problems = open_page(browser, path)
    page.evaluate(f"window.egcsReplay.seek({START + 900.0})")
    labels = page.eval_on_selector_all(".panel", "ps => ps.map((p) => p.dataset.label)")
    assert labels == ["random", "scripted"]
    dom = dom_state(page)
    n = len(state["cars"])
    halls = 2 * sim.floors  # the first panel's
    check({**dom, "cars": dom["cars"][:n], "halls": dom["halls"][:halls]}, state)
    assert dom["ended"] == ["false", "true"]
    assert dom["cars"][n:] == [{"position": 1.0, "state": "doors", "riders": 0}]
    assert short_end["t"] == T0 + 64.0 and short_end["cars"][0]["state"] == "doors"
    assert all(abs(px) <= 1.5 for px in dom["offsets"])
    assert problems == []
