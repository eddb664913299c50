"""Open a page in headless Chromium over the DevTools protocol and report what loaded.

Used by the report test: every image and video must load and the console must stay
free of errors. Chromium is Debian's ``chromium`` (``make test`` installs it where it
can); without it the test is skipped and says why.
"""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import tempfile
import time
import urllib.request
from pathlib import Path

CHECK = """
(async () => {
  const videos = [...document.querySelectorAll('video')];
  await Promise.all(videos.map(v => v.readyState >= 1 || v.error ? null : new Promise(done => {
    v.addEventListener('loadedmetadata', done, {once: true});
    v.addEventListener('error', done, {once: true});
    setTimeout(done, 15000);
  })));
  return JSON.stringify({
    images: [...document.images].map(i => ({src: i.src.slice(0, 60), ok: i.complete && i.naturalWidth > 0})),
    videos: videos.map(v => ({src: v.currentSrc || v.src, ok: v.readyState >= 1 && !v.error,
                              error: v.error ? v.error.code : null})),
  });
})()
"""


def find_chromium() -> str | None:
    for name in ("chromium", "chromium-browser", "google-chrome", "chrome"):
        if shutil.which(name):
            return shutil.which(name)
    return None


def open_page(path: Path, timeout: float = 60.0) -> dict:
    """{"images": [...], "videos": [...], "errors": [...]} for the page at ``path``."""
    import websocket

    binary = find_chromium()
    # Chromium's helper processes may still write to the profile as it is removed
    with tempfile.TemporaryDirectory(ignore_cleanup_errors=True) as profile:
        proc = subprocess.Popen([binary, "--headless=new", "--no-sandbox", "--disable-gpu", "--mute-audio",
                                 "--remote-debugging-port=0", f"--user-data-dir={profile}", "about:blank"],
                                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
        try:
            port_file = Path(profile) / "DevToolsActivePort"
            deadline = time.time() + timeout
            while not (port_file.is_file() and port_file.read_text().strip()):
                if time.time() > deadline or proc.poll() is not None:
                    raise RuntimeError("headless Chromium did not start")
                time.sleep(0.1)
            port = int(port_file.read_text().split()[0])
            targets = json.loads(urllib.request.urlopen(f"http://127.0.0.1:{port}/json", timeout=10).read())
            page = next(t for t in targets if t["type"] == "page")
            ws = websocket.create_connection(page["webSocketDebuggerUrl"], timeout=timeout, suppress_origin=True)
            ids = iter(range(1, 10_000))
            errors: list[str] = []

            def call(method: str, wait_for: str | None = None, **params) -> dict:
                key = next(ids)
                ws.send(json.dumps({"id": key, "method": method, "params": params}))
                result, seen = None, wait_for is None
                while result is None or not seen:
                    msg = json.loads(ws.recv())
                    m = msg.get("method")
                    if m == "Runtime.consoleAPICalled" and msg["params"]["type"] in ("error", "assert"):
                        errors.append(" ".join(str(a.get("value", a.get("description"))) for a in msg["params"]["args"]))
                    elif m == "Runtime.exceptionThrown":
                        errors.append(msg["params"]["exceptionDetails"].get("text", "exception"))
                    elif m == "Log.entryAdded" and msg["params"]["entry"]["level"] == "error":
                        errors.append(msg["params"]["entry"].get("text", "") + " " + msg["params"]["entry"].get("url", ""))
                    elif m == wait_for:
                        seen = True
                    if msg.get("id") == key:
                        result = msg.get("result", {})
                return result

            for domain in ("Runtime", "Log", "Page"):
                call(f"{domain}.enable")
            call("Page.navigate", wait_for="Page.loadEventFired", url=path.resolve().as_uri())
            found = call("Runtime.evaluate", expression=CHECK, awaitPromise=True, returnByValue=True)
            time.sleep(0.5)
            call("Runtime.evaluate", expression="1")  # collects console messages that arrived meanwhile
            ws.close()
            return {**json.loads(found["result"]["value"]), "errors": errors}
        finally:
            os.killpg(proc.pid, signal.SIGKILL)  # the browser and its helpers
            proc.wait()
