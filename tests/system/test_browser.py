"""Headless Chromium loads report.html with no console errors and every figure displayed.

Chromium and its driver come from the Debian packages (``chromium``,
``chromium-driver``; ``.ci/run`` installs them).  Skipped only when they are
missing outside CI; under CI (``CI`` set) a missing browser is a failure.
"""

from __future__ import annotations

import os
import shutil
from pathlib import Path

import pytest

CHROMIUM = "/usr/bin/chromium"
DRIVER = "/usr/bin/chromedriver"

pytestmark = pytest.mark.browser


def _have_browser() -> bool:
    return Path(CHROMIUM).is_file() and (Path(DRIVER).exists() or shutil.which("chromedriver"))


@pytest.fixture(scope="module")
def driver(tmp_path_factory):
    if not _have_browser():
        if os.environ.get("CI"):
            pytest.fail(f"CI is set but {CHROMIUM} / {DRIVER} are missing: install the Debian "
                        "packages chromium and chromium-driver")
        pytest.skip("chromium not installed (and CI not set)")
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    opts = webdriver.ChromeOptions()
    opts.binary_location = CHROMIUM
    for arg in ("--headless=new", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage",
                "--disable-background-networking", "--disable-component-update",
                "--disable-sync", "--no-first-run",
                f"--user-data-dir={tmp_path_factory.mktemp('chromium-profile')}"):
        opts.add_argument(arg)
    opts.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    drv = webdriver.Chrome(options=opts, service=Service(DRIVER))
    yield drv
    drv.quit()


@pytest.fixture(scope="module")
def report_dir(paper_report):
    """The paper example's report, built once per session (tests/conftest.py)."""
    return paper_report.out


def _check_page(driver, page: Path) -> int:
    driver.get_log("browser")  # drop entries of earlier pages
    driver.get(page.resolve().as_uri())
    driver.execute_script("return document.readyState")
    severe = [e for e in driver.get_log("browser") if e.get("level") == "SEVERE"]
    assert severe == []
    images = driver.execute_script(
        "return Array.from(document.images).map(i => "
        "[i.getAttribute('src'), i.complete, i.naturalWidth, i.offsetWidth > 0 && "
        "i.offsetHeight > 0]);")
    assert images, "no <img> on the page"
    for src, complete, width, shown in images:
        assert complete and width > 0 and shown, src
    return len(images)


def test_report_html_in_chromium(driver, report_dir):
    n = _check_page(driver, report_dir / "report.html")
    assert n == len(list((report_dir / "figures").glob("*.png")))
    assert driver.title == "eavesguard design report"


@pytest.fixture(scope="module")
def unstable_report_dir(unstable_report):
    """examples/unstable.toml's report, built once per session (tests/conftest.py)."""
    return unstable_report.out


def test_unstable_report_html_in_chromium(driver, unstable_report_dir):
    # examples/unstable.toml: the report of an unstable plant (docs/theory.md §13)
    n = _check_page(driver, unstable_report_dir / "report.html")
    assert n == len(list((unstable_report_dir / "figures").glob("*.png"))) == 1
    assert driver.title == "eavesguard design report"


def test_broken_image_is_detected(driver, tmp_path):
    # the check itself must be able to fail: a missing figure is reported
    page = tmp_path / "broken.html"
    page.write_text('<!DOCTYPE html><html><head><title>t</title><link rel="icon" '
                    'href="data:,"></head><body><img src="figures/missing.png" alt="x">'
                    "</body></html>")
    with pytest.raises(AssertionError):
        _check_page(driver, page)
