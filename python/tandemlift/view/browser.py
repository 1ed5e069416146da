"""A replay page in headless Chromium, for tests and benchmarks: Debian's ``chromium`` driven
through its matching ``chromedriver`` by Selenium (``scripts/install_browser.sh`` installs
both). WebGL renders on the CPU (SwiftShader), so no GPU or display is needed.

:class:`Browser` opens pages from ``file://`` with every network request sent to a closed port,
reads the console, calls the page's test hook (``window.tandemlift``: ``setTime``, ``toScreen``,
``state``, ``timeFrames``) and takes screenshots as (H, W, 3) uint8 arrays.
"""

from __future__ import annotations

import io
import shutil
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

CHROMIUM = "/usr/bin/chromium"
CHROMEDRIVER = "/usr/bin/chromedriver"

#: Chromium's switches: headless as root, software WebGL, nothing fetched from anywhere (the
#: proxy is a closed local port, so a request the page should not make fails).
SWITCHES = (
    "--headless=new",
    "--no-sandbox",
    "--disable-gpu",
    "--use-angle=swiftshader",
    "--enable-unsafe-swiftshader",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--disable-extensions",
    "--no-first-run",
    "--no-default-browser-check",
    "--disable-dev-shm-usage",
    "--proxy-server=http://127.0.0.1:9",
    "--force-device-scale-factor=1",
)


def missing() -> str | None:
    """Why a browser cannot be started here (None when it can)."""
    for path in (CHROMIUM, CHROMEDRIVER):
        if not Path(path).exists():
            return f"{path} is missing (scripts/install_browser.sh installs it)"
    try:
        import selenium  # noqa: F401
    except ImportError:
        return "selenium is not installed (requirements.txt)"
    return None


class Browser:
    """One headless Chromium with a fresh profile; use as a context manager."""

    def __init__(self, width: int = 1400, height: int = 900):
        from selenium import webdriver
        from selenium.webdriver.chrome.service import Service

        self.profile = tempfile.mkdtemp(prefix="tandemlift-chromium-")
        opts = webdriver.ChromeOptions()
        opts.binary_location = CHROMIUM
        for s in SWITCHES:
            opts.add_argument(s)
        opts.add_argument(f"--user-data-dir={self.profile}")
        opts.add_argument(f"--window-size={width},{height}")
        opts.set_capability("goog:loggingPrefs", {"browser": "ALL"})
        self.driver = webdriver.Chrome(options=opts, service=Service(CHROMEDRIVER))
        self.driver.set_page_load_timeout(120)

    def __enter__(self) -> Browser:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        try:
            self.driver.quit()
        finally:
            shutil.rmtree(self.profile, ignore_errors=True)

    def open(self, page: Path, timeout: float = 90.0) -> None:
        """Loads ``page`` from ``file://`` and waits until the replay is drawn (or failed)."""
        self.driver.get(Path(page).resolve().as_uri())
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            state = self.driver.execute_script(
                "const h = window.tandemlift; return h ? [h.ready, h.error] : [false, null];"
            )
            if state[1]:
                raise RuntimeError(f"the replay failed: {state[1]}")
            if state[0]:
                return
            time.sleep(0.2)
        raise TimeoutError(f"the replay page was not ready after {timeout} s")

    def js(self, script: str, *args: Any) -> Any:
        """Runs ``script`` (a function body; ``arguments`` are ``args``) in the page."""
        return self.driver.execute_script(script, *args)

    def console(self) -> list[dict[str, Any]]:
        """The console entries since the last call (level, message)."""
        return self.driver.get_log("browser")

    def screenshot(self) -> np.ndarray:
        """The viewport as an (H, W, 3) uint8 array."""
        from PIL import Image

        png = self.driver.get_screenshot_as_png()
        return np.asarray(Image.open(io.BytesIO(png)).convert("RGB"))

    def device_pixel_ratio(self) -> float:
        return float(self.js("return window.devicePixelRatio;"))
