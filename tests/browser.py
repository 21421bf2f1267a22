"""Headless Chromium helpers for the replay tests (Debian's chromium)."""

from __future__ import annotations

import html
import json
import re
from pathlib import Path

from drake_synergy.replay_render import chromium_path, run_chromium

CHROMIUM = chromium_path()
_PROBE_HEAD = """<script>
window.__errors = [];
window.addEventListener("error", e => window.__errors.push(String(e.message)));
window.addEventListener(
  "unhandledrejection", e => window.__errors.push(String(e.reason)));
</script>"""
# After the page settled: the animation's duration, the page errors, and the
# viewer's rendering of its first frame (meshcat's own capture_image).
_PROBE_TAIL = """<script>
setTimeout(() => {
  const probe = {duration: viewer.animator.duration, errors: window.__errors};
  try { probe.image = viewer.capture_image(640, 480); }
  catch (e) { probe.errors.push("capture_image: " + e); }
  const out = document.createElement("pre");
  out.id = "probe";
  out.textContent = JSON.stringify(probe);
  document.body.appendChild(out);
}, 2500);
</script>"""


def _run(args, tmp_path: Path, timeout=30, attempts=4):
    """Headless Chromium, as the package's replay renderer runs it."""
    return run_chromium(args, tmp_path, timeout, attempts)


def probe(page: Path, tmp_path: Path) -> dict:
    """Loads the page offline; returns {"duration": s, "errors": [...],
    "image": PNG data URL of the viewer's first rendered frame}. (Chromium's
    --dump-dom; its --screenshot hangs now and then under SwiftShader.)"""
    text = page.read_text()
    text = text.replace("<head>", "<head>" + _PROBE_HEAD, 1)
    text = text.replace("</body>", _PROBE_TAIL + "</body>", 1)
    probed = tmp_path / f"probe_{page.name}"
    probed.write_text(text)
    result = _run(
        ["--virtual-time-budget=6000", "--dump-dom", probed.as_uri()], tmp_path
    )
    match = re.search(r'<pre id="probe">(.*?)</pre>', result.stdout, re.DOTALL)
    if match is None:
        raise AssertionError(f"page did not finish loading:\n{result.stderr[-2000:]}")
    return json.loads(html.unescape(match.group(1)))


def image(info: dict):
    """The probe's rendered frame as an RGB array (H, W, 3)."""
    import base64
    import io

    import numpy as np
    from PIL import Image

    data = base64.b64decode(info["image"].split(",", 1)[1])
    return np.asarray(Image.open(io.BytesIO(data)).convert("RGB"))


def changed_against_empty_scene(info: dict, result, tmp_path: Path) -> float:
    """The fraction of a replay's pixels (``info`` of ``probe``) that differ
    from an empty Meshcat scene under the same camera as ``result``'s
    (a runs.RunResult): whether the hands are in view."""
    import numpy as np

    from drake_synergy import replay

    empty = replay.make_meshcat()
    replay.set_camera_for_scene(empty, result.built, result.scenario)
    empty_page = tmp_path / "empty.html"
    replay.export_html(empty, empty_page)
    a = image(info)
    b = image(probe(empty_page, tmp_path))
    changed = np.any(
        np.abs(a[..., :3].astype(int) - b[..., :3].astype(int)) > 16, axis=2
    )
    return float(changed.mean())
