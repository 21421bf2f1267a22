"""Renders a Meshcat replay (its StaticHtml page) to PNG in headless Chromium.

The page is loaded offline with an added script that pauses the recorded
animation, seeks it to a time (default: its end, the final grasp) and
returns the viewer's own rendering of that frame (meshcat's
``capture_image``) through ``--dump-dom``; WebGL runs on SwiftShader.
(Chromium's ``--screenshot`` hangs now and then under SwiftShader.) A run
that hangs is killed with its whole process group and retried.
"""

from __future__ import annotations

import base64
import html
import json
import os
import re
import shutil
import signal
import subprocess
import tempfile
from pathlib import Path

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
_TAIL = """<script>
setTimeout(() => {
  const probe = {errors: []};
  try {
    const animator = viewer.animator;
    animator.pause();
    const time = %(time)s;
    animator.seek(time === null ? animator.duration : time);
    probe.duration = animator.duration;
  } catch (e) { probe.errors.push("seek: " + e); }
  setTimeout(() => {
    try { probe.image = viewer.capture_image(%(width)d, %(height)d); }
    catch (e) { probe.errors.push("capture_image: " + e); }
    const out = document.createElement("pre");
    out.id = "probe";
    out.textContent = JSON.stringify(probe);
    document.body.appendChild(out);
  }, 500);
}, 2500);
</script>"""


def chromium_path() -> str | None:
    """The Chromium executable, or None (``apt-get install chromium``)."""
    return shutil.which("chromium") or shutil.which("chromium-browser")


def run_chromium(
    args, folder: Path, timeout: float = 30, attempts: int = 4
) -> subprocess.CompletedProcess:
    """Runs headless Chromium (FLAGS, a fresh profile in ``folder``) in its
    own process group, output to files (a hung renderer cannot block pipes);
    a run that hangs is killed with its whole group and retried."""
    executable = chromium_path()
    if executable is None:
        raise RuntimeError("headless Chromium not found (apt-get install chromium)")
    for attempt in range(attempts):
        run_dir = Path(tempfile.mkdtemp(prefix="chromium", dir=folder))
        out, err = run_dir / "stdout", run_dir / "stderr"
        with open(out, "w") as stdout, open(err, "w") as stderr:
            process = subprocess.Popen(
                [executable, *FLAGS, f"--user-data-dir={run_dir / 'profile'}", *args],
                stdout=stdout,
                stderr=stderr,
                start_new_session=True,
            )
            try:
                process.wait(timeout=timeout)
            except subprocess.TimeoutExpired:
                os.killpg(process.pid, signal.SIGKILL)
                process.wait()
                if attempt == attempts - 1:
                    raise
                continue
        return subprocess.CompletedProcess(
            process.args, process.returncode, out.read_text(), err.read_text()
        )
    raise RuntimeError("unreachable")


def render_replay(
    page_html: str,
    png_path: str | os.PathLike,
    *,
    time: float | None = None,
    size=(640, 480),
    timeout: float = 60.0,
    attempts: int = 3,
) -> Path:
    """Writes the replay's frame at ``time`` (s; None: the end) as PNG.

    Raises:
        RuntimeError: without Chromium, or when the page does not render.
    """
    width, height = size
    tail = _TAIL % {
        "time": "null" if time is None else repr(float(time)),
        "width": width,
        "height": height,
    }
    text = page_html.replace("</body>", tail + "</body>", 1)
    with tempfile.TemporaryDirectory(prefix="replay_render") as folder:
        page = Path(folder) / "page.html"
        page.write_text(text)
        dom = run_chromium(
            ["--virtual-time-budget=8000", "--dump-dom", page.as_uri()],
            Path(folder),
            timeout,
            attempts,
        ).stdout
    match = re.search(r'<pre id="probe">(.*?)</pre>', dom, re.DOTALL)
    if match is None:
        raise RuntimeError("the replay page did not finish loading in Chromium")
    probe = json.loads(html.unescape(match.group(1)))
    if "image" not in probe:
        raise RuntimeError(f"the replay did not render: {probe['errors']}")
    data = base64.b64decode(probe["image"].split(",", 1)[1])
    path = Path(png_path)
    path.write_bytes(data)
    return path
