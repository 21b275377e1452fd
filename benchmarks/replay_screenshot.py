"""The README's replay picture: one morning-peak hour of ``office_4car`` under four
dispatchers side by side, opened in headless Chromium and photographed at 08:50.

    python benchmarks/replay_screenshot.py [--out benchmarks/figures/replay.png]

Needs Playwright and Chromium (``apt-get install chromium``), as the browser tests do.
"""

from __future__ import annotations

import argparse
import os
import shutil
import tempfile
from pathlib import Path

from playwright.sync_api import sync_playwright

from egcs.cli import main as egcs


def run() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="benchmarks/figures/replay.png")
    parser.add_argument("--policies", default="naive,collective,eta,dqn:office_4car")
    parser.add_argument("--at", default="08:50", help="time of day to photograph (HH:MM)")
    args = parser.parse_args()
    hours, minutes = (int(x) for x in args.at.split(":"))
    chromium = os.environ.get("EGCS_CHROMIUM") or shutil.which("chromium")
    with tempfile.TemporaryDirectory() as tmp:
        html = Path(tmp) / "day.html"
        command = ["replay", "--config", "office_4car", "--policy", args.policies]
        if egcs([*command, "--window", "08:30-09:30", "--out", str(html)]):
            raise SystemExit(2)
        with sync_playwright() as p:
            browser = p.chromium.launch(executable_path=chromium, args=["--no-sandbox"])
            page = browser.new_page(viewport={"width": 1600, "height": 560})
            page.goto(html.as_uri())
            page.evaluate(f"window.egcsReplay.seek({hours * 3600 + minutes * 60})")
            page.screenshot(path=args.out, full_page=True)
            browser.close()
    print(f"wrote {args.out}: office_4car seed 0, {args.policies} at {args.at}")


if __name__ == "__main__":
    run()
