"""Check the Snakemake report (``snakemake --report results/report.html``) the way a user sees it: rendered by a
real browser (headless Chromium), not just as a file.

``python -m hoi.viz.report_check results/report.html --expect "Tables" --expect "Qualitative"`` renders the
report, lets its scripts run, and fails unless every expected text is on the rendered page; it also fails when
the file pulls anything from the network (the report must be self-contained, to be mailed or archived).
"""

from __future__ import annotations

import argparse
import re
import shutil
import subprocess
import sys
import tempfile
from collections.abc import Sequence
from pathlib import Path

#: Debian's Chromium, then the names other distributions use.
BROWSERS = ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable")


class ReportError(RuntimeError):
    """The report is missing, not self-contained, or does not render what it should (the message says which)."""


def find_browser() -> str | None:
    """The first headless-capable Chromium on ``PATH``, or None."""
    return next((shutil.which(b) for b in BROWSERS if shutil.which(b)), None)


def external_references(html: str) -> list[str]:
    """``src``/``href`` attributes that load from the network (``http(s)://`` or protocol-relative), excluding plain
    links a user may click (``<a href>``)."""
    refs = []
    for tag, attr, url in re.findall(r"<(\w+)[^>]*?\b(src|href)\s*=\s*[\"']((?:https?:)?//[^\"']+)[\"']", html):
        if tag.lower() != "a":
            refs.append(f"<{tag} {attr}={url}>")
    return refs


def render_dom(
    html_path: str | Path,
    browser: str | None = None,
    budget_ms: int = 15000,
    timeout_s: float = 120.0,
    screenshot: str | Path | None = None,
) -> str:
    """The page's DOM after its scripts ran, from headless Chromium (``--dump-dom``); ``html_path`` is a file or an
    ``http(s)://`` URL. With ``screenshot``, a PNG of the same page (1400 x 900) is written there too."""
    browser = browser or find_browser()
    if browser is None:
        raise ReportError("no Chromium found (Debian: apt-get install chromium)")
    if str(html_path).startswith(("http://", "https://")):
        where = url = str(html_path)
    else:
        path = Path(html_path).resolve()
        if not path.is_file():
            raise ReportError(f"{path}: no such report (build it with snakemake --report {path})")
        where, url = path, path.as_uri()

    def chromium(*args: str) -> subprocess.CompletedProcess:
        with tempfile.TemporaryDirectory() as profile:
            cmd = [
                browser,
                "--headless",
                "--no-sandbox",
                "--disable-gpu",
                "--disable-dev-shm-usage",
                f"--user-data-dir={profile}",
                f"--virtual-time-budget={int(budget_ms)}",
                *args,
                url,
            ]
            return subprocess.run(cmd, capture_output=True, text=True, timeout=timeout_s)

    proc = chromium("--dump-dom")
    if proc.returncode != 0 or not proc.stdout.strip():
        raise ReportError(f"{where}: {browser} could not render it (exit {proc.returncode}): {proc.stderr[-800:]}")
    if screenshot is not None:
        shot = chromium("--window-size=1400,900", f"--screenshot={Path(screenshot).resolve()}")
        if shot.returncode != 0 or not Path(screenshot).is_file():
            raise ReportError(f"{where}: {browser} could not take a screenshot: {shot.stderr[-800:]}")
    return proc.stdout


def check_report(html_path: str | Path, expect: Sequence[str], browser: str | None = None) -> str:
    """Fail (:class:`ReportError`) unless the report is self-contained and its rendered page shows every text of
    ``expect``; returns the rendered DOM."""
    path = Path(html_path)
    try:
        html = path.read_text(errors="replace")
    except OSError as e:
        raise ReportError(f"{path}: cannot read the report ({e})") from None
    ext = external_references(html)
    if ext:
        raise ReportError(f"{path}: not self-contained, it loads {len(ext)} resources from the network: {ext[:5]}")
    dom = render_dom(path, browser)
    text = visible_text(dom)
    missing = [e for e in expect if e not in text]
    if missing:
        raise ReportError(f"{path}: the rendered page lacks {missing} (it shows: {text[:300]!r}...)")
    return dom


def visible_text(dom: str) -> str:
    """The text a reader sees in a DOM: without scripts, styles and tags, whitespace collapsed."""
    body = re.sub(r"<(script|style|template)\b[^>]*>.*?</\1\s*>", " ", dom, flags=re.S | re.I)
    return re.sub(r"\s+", " ", re.sub(r"<[^>]+>", " ", body)).strip()


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("report", help="the report HTML (snakemake --report PATH)")
    ap.add_argument("--expect", action="append", default=[], help="a text the rendered page must show (repeatable)")
    ap.add_argument("--browser", default=None, help="the Chromium executable (default: found on PATH)")
    args = ap.parse_args(argv)
    try:
        check_report(args.report, args.expect, args.browser)
    except ReportError as e:
        print(f"report check failed: {e}", file=sys.stderr)
        return 1
    print(f"{args.report}: self-contained, renders in a browser, shows {len(args.expect)} expected texts")
    return 0


if __name__ == "__main__":
    sys.exit(main())
