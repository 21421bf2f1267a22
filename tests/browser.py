"""Headless Chromium helpers for the replay tests (Debian's chromium)."""

from __future__ import annotations

import html
import json
import re
import shutil
import subprocess
from pathlib import Path

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
FLAGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--enable-unsafe-swiftshader",
    "--use-angle=swiftshader",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--disable-quic",
    "--no-first-run",
    "--window-size=800,600",
]
_PROBE_HEAD = """<script>
window.__errors = [];
window.addEventListener("error", e => window.__errors.push(String(e.message)));
window.addEventListener(
  "unhandledrejection", e => window.__errors.push(String(e.reason)));
</script>"""
_PROBE_TAIL = """<script>
setTimeout(() => {
  document.title = "PROBE" + JSON.stringify({
    duration: viewer.animator.duration, errors: window.__errors});
}, 2500);
</script>"""


def _run(args, tmp_path: Path, timeout=60, attempts=2):
    """Runs headless Chromium; a rare hang at exit is retried once."""
    for attempt in range(attempts):
        profile = tmp_path / f"profile{len(list(tmp_path.glob('profile*')))}"
        try:
            return subprocess.run(
                [CHROMIUM, *FLAGS, f"--user-data-dir={profile}", *args],
                capture_output=True,
                text=True,
                timeout=timeout,
            )
        except subprocess.TimeoutExpired:
            if attempt == attempts - 1:
                raise


def probe(page: Path, tmp_path: Path) -> dict:
    """Loads the page offline; returns {"duration": s, "errors": [...]}."""
    text = page.read_text()
    text = text.replace("<head>", "<head>" + _PROBE_HEAD, 1)
    text = text.replace("</body>", _PROBE_TAIL + "</body>", 1)
    probed = tmp_path / f"probe_{page.name}"
    probed.write_text(text)
    result = _run(
        ["--virtual-time-budget=6000", "--dump-dom", probed.as_uri()], tmp_path
    )
    match = re.search(r"<title>PROBE(.*?)</title>", result.stdout, re.DOTALL)
    if match is None:
        raise AssertionError(f"page did not finish loading:\n{result.stderr[-2000:]}")
    return json.loads(html.unescape(match.group(1)))


def screenshot(page: Path, png: Path, tmp_path: Path) -> Path:
    result = _run(
        ["--virtual-time-budget=4000", f"--screenshot={png}", page.as_uri()], tmp_path
    )
    if not png.exists():
        raise AssertionError(f"no screenshot:\n{result.stderr[-2000:]}")
    return png
