"""Screenshots of Rerun recordings as the web viewer shows them (not part of the test suite).

    python tools/rrd_screenshots.py RUN_DIR/run.rrd --out shots/ [--wait 25] [--size 1280x800]
    python tools/rrd_screenshots.py SWEEP_DIR/sweep.rrd SWEEP_DIR/*/run.rrd --out shots/ --name sweep

Serves the files with the installed Rerun CLI (``rerun --serve-web --bind 127.0.0.1``: a
gRPC server holding the recordings and an HTTP server for the web viewer, both on
local ports chosen here), opens the viewer in a headless Chromium driven by
Playwright, waits for it to load and draw, and saves a PNG of the whole page. With
several files the viewer opens on the first recording it receives; ``--select``
clicks further recordings in the viewer's recording list (by their recording id) and
saves one screenshot each.

Requirements (not installed by the project): Debian's ``chromium`` package
(``apt-get install -y chromium``) and ``pip install playwright``; the browser is the
system one (``executable_path``), so ``playwright install`` is never needed. Chromium
draws WebGL with its software rasteriser (SwiftShader), hence the long default wait.

Exit status: 0 if every screenshot was saved, 1 otherwise (the viewer's log is
printed to stderr).
"""

from __future__ import annotations

import argparse
import base64
import os
import shutil
import signal
import socket
import tempfile
import subprocess
import sys
import time
from pathlib import Path

CHROMIUM_ARGS = [
    "--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
    "--disable-component-update", "--disable-sync", "--no-first-run",
    # WebGL through the software rasteriser (there is no GPU); the viewer needs WebGL 2 or WebGPU.
    "--use-angle=swiftshader", "--enable-unsafe-swiftshader",
]


def free_port() -> int:
    """A TCP port on 127.0.0.1 that was free a moment ago."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def wait_for_port(port: int, timeout: float) -> None:
    """Block until something listens on 127.0.0.1:``port``; raise ``TimeoutError`` otherwise."""
    t_end = time.monotonic() + timeout
    while time.monotonic() < t_end:
        with socket.socket() as s:
            if s.connect_ex(("127.0.0.1", port)) == 0:
                return
        time.sleep(0.2)
    raise TimeoutError(f"nothing listens on 127.0.0.1:{port} after {timeout:g} s")


def serve(files: list[Path], grpc_port: int, web_port: int, log) -> subprocess.Popen:
    """Start ``rerun --serve-web`` on the files in a session of its own; its output goes to ``log``."""
    rerun = shutil.which("rerun")
    if rerun is None:
        raise SystemExit("error: the 'rerun' CLI is not on PATH (pip install rerun-sdk)")
    cmd = [rerun, "--serve-web", "--bind", "127.0.0.1", "--port", str(grpc_port),
           "--web-viewer-port", str(web_port), "--hide-welcome-screen", *map(str, files)]
    return subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT, start_new_session=True)


def stop(proc: subprocess.Popen) -> None:
    """End the server started by :func:`serve` (its whole process group: the CLI wrapper and the viewer)."""
    try:
        os.killpg(proc.pid, signal.SIGTERM)
        proc.wait(timeout=10)
    except ProcessLookupError:
        pass
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait(timeout=10)


def settle_and_shoot(page, cdp, path: Path, wait: float, timeout: float, *, n_same: int = 3) -> Path:
    """Wait ``wait`` s, then capture every 5 s until the picture has not changed for ``n_same`` captures.

    A capture that takes long means the viewer was busy (decoding the recording,
    compiling shaders): the count starts again, since an unchanged picture then
    says nothing about being done. Gives up after ``timeout`` s and keeps the last.
    """
    page.wait_for_timeout(1000 * wait)
    t_end = time.monotonic() + timeout
    previous, same = None, 0
    while True:
        t0 = time.monotonic()
        # CDP's capture, not page.screenshot: the latter waits for an idle frame, which a
        # viewer that is busy loading may not give within Playwright's 30 s.
        png = base64.b64decode(cdp.send("Page.captureScreenshot", {"format": "png"})["data"])
        busy = time.monotonic() - t0 > 5.0
        same = 0 if busy or png != previous else same + 1
        if same >= n_same - 1 or time.monotonic() > t_end:
            break
        previous = png
        page.wait_for_timeout(5000)
    path.write_bytes(png)
    return path


def screenshots(files: list[Path], out: Path, name: str, *, wait: float, timeout: float, width: int,
                height: int, select: list[str]) -> list[Path]:
    """Serve ``files``, load them in Chromium and save ``<out>/<name>.png`` (+ one per ``select``)."""
    from playwright.sync_api import sync_playwright

    chromium = shutil.which("chromium")
    if chromium is None:
        raise SystemExit("error: no 'chromium' on PATH (apt-get install -y chromium)")
    grpc_port, web_port = free_port(), free_port()
    log = tempfile.TemporaryFile(mode="w+")
    proc = serve(files, grpc_port, web_port, log)
    saved: list[Path] = []
    try:
        wait_for_port(web_port, 30)
        wait_for_port(grpc_port, 30)
        url = f"http://127.0.0.1:{web_port}/?url=rerun%2Bhttp://127.0.0.1:{grpc_port}/proxy"
        with sync_playwright() as pw:
            browser = pw.chromium.launch(executable_path=chromium, args=CHROMIUM_ARGS)
            page = browser.new_page(viewport={"width": width, "height": height})
            page.goto(url)
            cdp = page.context.new_cdp_session(page)
            saved.append(settle_and_shoot(page, cdp, out / f"{name}.png", wait, timeout))
            for rec in select:
                page.get_by_text(rec, exact=True).first.click()
                saved.append(settle_and_shoot(page, cdp, out / f"{name}_{rec}.png", min(wait, 10), timeout))
            browser.close()
    except BaseException:
        stop(proc)
        log.seek(0)
        print(log.read(), file=sys.stderr)
        raise
    stop(proc)
    return saved


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python tools/rrd_screenshots.py", description=__doc__.split("\n\n")[0])
    ap.add_argument("files", type=Path, nargs="+", help=".rrd files to serve (one viewer)")
    ap.add_argument("--out", type=Path, required=True, help="directory of the PNGs")
    ap.add_argument("--name", default=None, help="PNG stem (default: the first file's parent directory name)")
    ap.add_argument("--wait", type=float, default=25.0, help="seconds to let the viewer load and draw (20-30)")
    ap.add_argument("--timeout", type=float, default=300.0,
                    help="seconds to wait, after --wait, for the picture to stop changing")
    ap.add_argument("--size", default="1280x800", help="viewport WIDTHxHEIGHT in CSS pixels")
    ap.add_argument("--select", nargs="*", default=[], help="recording ids to click and shoot as well")
    args = ap.parse_args(argv)
    missing = [str(f) for f in args.files if not f.is_file()]
    if missing:
        print(f"error: no such file: {', '.join(missing)}", file=sys.stderr)
        return 1
    try:
        width, height = (int(v) for v in args.size.lower().split("x"))
    except ValueError:
        print(f"error: --size must be WIDTHxHEIGHT, e.g. 1280x800; got {args.size!r}", file=sys.stderr)
        return 1
    args.out.mkdir(parents=True, exist_ok=True)
    name = args.name or args.files[0].resolve().parent.name
    for path in screenshots(args.files, args.out, name, wait=args.wait, timeout=args.timeout, width=width, height=height,
                            select=args.select):
        print(path)
    return 0


if __name__ == "__main__":
    sys.exit(main())
