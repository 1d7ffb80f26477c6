"""Screenshots of ``coopgvf view`` pages for the docs (docs/figures/view-*.png).

Usage (with the test extra, which holds playwright, and Debian's Chromium)::

    coopgvf run paper-2d --out out/paper-2d && coopgvf view out/paper-2d
    coopgvf run escort-c172 --out out/escort-c172 && coopgvf view out/escort-c172
    python docs/view_screenshots.py out/paper-2d/view.html docs/figures/view-paper-2d.png
    python docs/view_screenshots.py out/escort-c172/view.html docs/figures/view-escort.png

The page is opened in headless Chromium, moved to 60 % of the run (``--at``) and saved whole.
"""

from __future__ import annotations

import argparse
from pathlib import Path

ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--no-first-run"]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("page", type=Path)
    parser.add_argument("png", type=Path)
    parser.add_argument("--at", type=float, default=0.6, help="fraction of the run shown")
    parser.add_argument("--chromium", default="/usr/bin/chromium")
    args = parser.parse_args()
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=args.chromium, args=ARGS)
        try:
            page = browser.new_page(viewport={"width": 1400, "height": 1000})
            page.goto(args.page.resolve().as_uri())
            page.wait_for_function("window.coopgvfReady === true", timeout=120000)
            page.evaluate("""(at) => {
                const div = document.getElementById('view');
                const steps = div.layout.sliders[0].steps;
                const step = steps[Math.round(at * (steps.length - 1))];
                return Plotly.animate(div, step.args[0], step.args[1]);
            }""", args.at)
            page.wait_for_timeout(1500)
            page.screenshot(path=str(args.png), full_page=True)
        finally:
            browser.close()
    print(f"screenshot written to {args.png}")


if __name__ == "__main__":
    main()
