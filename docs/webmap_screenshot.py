"""How docs/webmap.png was made: serve a memory, ask through the page, click a memory, screenshot.

    python docs/webmap_screenshot.py MEMDIR "QUESTION" docs/webmap.png [--vlm sim]

Needs Debian's chromium (/usr/bin/chromium) and the dev extra (playwright). The server runs on a
free loopback port and is stopped at the end.
"""

from __future__ import annotations

import argparse
import re
import subprocess
import sys
import time

from playwright.sync_api import sync_playwright

ARGS = ["--no-sandbox", "--disable-gpu", "--disable-background-networking", "--disable-component-update"]


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("memory")
    p.add_argument("question")
    p.add_argument("out")
    p.add_argument("--vlm")
    args = p.parse_args()
    cmd = [sys.executable, "-m", "metamemory", "serve", "--memory", args.memory, "--port", "0"]
    cmd += ["--vlm", args.vlm] if args.vlm else []
    server = subprocess.Popen(cmd, stderr=subprocess.PIPE, text=True)
    try:
        url = None
        deadline = time.monotonic() + 180
        while url is None and time.monotonic() < deadline:
            line = server.stderr.readline()
            if not line:
                raise SystemExit("the server exited before it served")
            match = re.search(r"on (http://\S+) ", line)
            url = match.group(1) if match else None
        with sync_playwright() as pw:
            browser = pw.chromium.launch(executable_path="/usr/bin/chromium", args=ARGS)
            page = browser.new_page(viewport={"width": 1280, "height": 640})
            page.goto(url + "/")
            page.wait_for_function("document.getElementById('status').textContent.includes('memories')")
            page.fill("#question", args.question)
            page.click("#ask")
            page.wait_for_function("document.getElementById('map').dataset.answer !== undefined", timeout=60_000)
            ev = page.evaluate("(window.metamemoryMap.state.answer.evidence || [])[0]")
            if ev:  # show the evidence memory's caption and tile too
                px, py = page.evaluate(f"window.metamemoryMap.toScreen({ev['x']}, {ev['y']})")
                box = page.locator("#map").bounding_box()
                page.mouse.click(box["x"] + px, box["y"] + py)
                page.wait_for_timeout(800)
            page.screenshot(path=args.out)
            browser.close()
    finally:
        server.terminate()
        server.wait(timeout=30)
    print(args.out)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
