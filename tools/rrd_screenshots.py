"""Screenshots of Rerun recordings as the web viewer shows them (not part of the test suite).

    python tools/rrd_screenshots.py RUN_DIR/run.rrd --out shots/ [--wait 25] [--size 1280x800]
    python tools/rrd_screenshots.py SWEEP_DIR/sweep.rrd SWEEP_DIR/*/run.rrd --out shots/ --name sweep
    python tools/rrd_screenshots.py SWEEP_DIR/sweep.rrd SWEEP_DIR/*/run.rrd --out shots/ --name sweep \
        --select sweep-SWEEP_NAME 0-a1b2c3        # one screenshot per recording id (or file)
    python tools/rrd_screenshots.py A/run.rrd B/run.rrd --out shots/ --each   # one screenshot per file

Serves the files with the installed Rerun CLI (``rerun --serve-web --bind 127.0.0.1``: a
gRPC server holding the recordings and an HTTP server for the web viewer, both on
local ports chosen here), opens the viewer in a headless Chromium driven by
Playwright, waits for it to load and draw, and saves a PNG of the whole page. With
several files the viewer opens on the first recording it receives.

Selecting a recording. The viewer draws everything, its recording list included, on
one canvas: the page has no text to click. So ``--select`` (recording ids, read from
each file with Rerun's own reader, or file paths) and ``--each`` (every file) serve
each selected recording *alone*, in a viewer instance of its own, and shoot it
(``<name>_<recording id>.png``). Each PNG's path is printed as soon as it is written.
``--click X,Y ...`` then clicks at those page pixels one after the other (a tab of the
layout: on a canvas, a place is all there is to click) and shoots after each.

Requirements (not installed by the project): Debian's ``chromium`` package
(``apt-get install -y chromium``) and ``pip install playwright``; the browser is the
system one (``executable_path``), so ``playwright install`` is never needed. Chromium
draws WebGL with its software rasteriser (SwiftShader), hence the long default wait.

Exit status: 0 if every screenshot was saved, 1 otherwise (the viewer's log is
printed to stderr, after the paths of the PNGs already saved).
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


def recording_ids(path: Path) -> list[str]:
    """The recording ids of the recording stores in ``path`` (Rerun's own reader)."""
    from rerun.chunk import RrdReader

    return [str(r.recording_id) for r in RrdReader(path).recordings()]


def pick(files: list[Path], select: list[str]) -> list[tuple[str, Path]]:
    """(label, file) per entry of ``select``: a recording id held by one of ``files``, or one of the files.

    Raises
    ------
    SystemExit
        If an entry matches neither, listing the recording ids there are.
    """
    ids = {rid: f for f in files for rid in recording_ids(f)}
    by_path = {str(f): f for f in files} | {str(f.resolve()): f for f in files}
    out = []
    for sel in select:
        if sel in ids:
            out.append((sel, ids[sel]))
        elif sel in by_path or str(Path(sel).resolve()) in by_path:
            f = by_path.get(sel) or by_path[str(Path(sel).resolve())]
            out.append((label_of(f), f))
        else:
            raise SystemExit(f"error: --select {sel!r} is neither a recording id of the files nor one of them; "
                             f"recording ids: {', '.join(sorted(ids))}")
    return out


def label_of(path: Path) -> str:
    """A PNG suffix for one file: its first recording id, else its parent directory's name."""
    try:
        rid = recording_ids(path)
    except Exception:  # noqa: BLE001  (a label only)
        rid = []
    return (rid[0] if rid else path.resolve().parent.name).replace("/", "_").replace(" ", "_")


def shoot_served(files: list[Path], png: Path, *, wait: float, timeout: float, width: int, height: int,
                 chromium: str, clicks: list[tuple[int, int]] = (), on_saved=print) -> Path:
    """Serve ``files`` in a viewer instance of their own, load it in Chromium, save ``png``; then, per
    entry of ``clicks``, click there (page pixels: a tab of the layout) and save ``<png stem>_click<i>.png``."""
    from playwright.sync_api import sync_playwright

    grpc_port, web_port = free_port(), free_port()
    log = tempfile.TemporaryFile(mode="w+")
    proc = serve(files, grpc_port, web_port, log)
    try:
        wait_for_port(web_port, 30)
        wait_for_port(grpc_port, 30)
        url = f"http://127.0.0.1:{web_port}/?url=rerun%2Bhttp://127.0.0.1:{grpc_port}/proxy"
        with sync_playwright() as pw:
            browser = pw.chromium.launch(executable_path=chromium, args=CHROMIUM_ARGS)
            page = browser.new_page(viewport={"width": width, "height": height})
            page.goto(url)
            cdp = page.context.new_cdp_session(page)
            settle_and_shoot(page, cdp, png, wait, timeout)
            for i, (x, y) in enumerate(clicks, 1):
                on_saved(png)
                page.mouse.click(x, y)
                png = settle_and_shoot(page, cdp, png.with_name(f"{png.stem.split('_click')[0]}_click{i}.png"),
                                       min(wait, 5), timeout)
            browser.close()
    except BaseException:
        stop(proc)
        log.seek(0)
        print(log.read(), file=sys.stderr)
        raise
    stop(proc)
    return png


def screenshots(files: list[Path], out: Path, name: str, *, wait: float, timeout: float, width: int,
                height: int, select: list[str], each: bool = False, clicks: list[tuple[int, int]] = (),
                on_saved=print) -> list[Path]:
    """Serve ``files`` together and save ``<out>/<name>.png``; then each selected recording alone.

    ``select`` (recording ids or files) and ``each`` (every file) give one more PNG per
    recording, ``<out>/<name>_<label>.png``, each from a viewer that holds only it.
    ``on_saved`` is called with each PNG's path as soon as it is written.
    """
    chromium = shutil.which("chromium")
    if chromium is None:
        raise SystemExit("error: no 'chromium' on PATH (apt-get install -y chromium)")
    alone = pick(files, select) if select else []
    if each:
        alone += [(label_of(f), f) for f in files if f not in {p for _, p in alone}]
    kw = dict(wait=wait, timeout=timeout, width=width, height=height, chromium=chromium, clicks=list(clicks),
              on_saved=on_saved)
    saved: list[Path] = []
    if not alone or len(files) > 1:
        saved.append(shoot_served(files, out / f"{name}.png", **kw))
        on_saved(saved[-1])
    for label, f in alone:
        saved.append(shoot_served([f], out / f"{name}_{label}.png", **kw))
        on_saved(saved[-1])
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
    ap.add_argument("--select", nargs="*", default=[],
                    help="recording ids (or files) to shoot as well, each served alone in a viewer of its own")
    ap.add_argument("--each", action="store_true", help="shoot every file alone as well (one viewer each)")
    ap.add_argument("--click", nargs="*", default=[], metavar="X,Y",
                    help="after each screenshot, click at page pixel X,Y (e.g. a tab) and shoot again")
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
    try:
        clicks = [tuple(int(v) for v in c.split(",")) for c in args.click]
        if any(len(c) != 2 for c in clicks):
            raise ValueError
    except ValueError:
        print(f"error: --click takes X,Y page pixels, e.g. 120,50; got {args.click}", file=sys.stderr)
        return 1
    args.out.mkdir(parents=True, exist_ok=True)
    name = args.name or args.files[0].resolve().parent.name
    screenshots(args.files, args.out, name, wait=args.wait, timeout=args.timeout, width=width, height=height,
                select=args.select, each=args.each, clicks=clicks, on_saved=lambda p: print(p, flush=True))
    return 0


def _terminated(signum, frame):  # noqa: ARG001
    raise SystemExit(128 + signum)  # through the ``finally`` blocks that stop the viewer's server


if __name__ == "__main__":
    signal.signal(signal.SIGTERM, _terminated)  # e.g. from ``timeout``: the Rerun server ends too
    sys.exit(main())
