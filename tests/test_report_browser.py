"""The report opens in a real browser (headless Chromium) with every figure decoded.

Needs the Debian package ``chromium`` (``apt-get install -y --no-install-recommends
chromium``); skipped with that reason when no Chromium binary is on PATH. Network
access is disabled for the browser (every host name resolves to nothing), so any
external resource the page needed would fail to load.
"""

from __future__ import annotations

import json
import re
import shutil
import subprocess
from pathlib import Path

import pytest

from medirl import report
from test_report import make_study

BROWSER = next((shutil.which(b) for b in ("chromium", "chromium-browser", "google-chrome") if shutil.which(b)), None)
pytestmark = pytest.mark.skipif(
    BROWSER is None, reason="no Chromium on PATH: install the Debian package 'chromium' to run the browser check")

# Appended to a copy of the report: after the load event, record every <img> that did
# not decode (naturalWidth 0) into a <pre id="imgcheck"> that --dump-dom prints.
CHECK = """<script>
window.addEventListener('load', function () {
  var imgs = Array.prototype.slice.call(document.images);
  var bad = imgs.filter(function (i) { return !(i.complete && i.naturalWidth > 0 && i.naturalHeight > 0); })
                .map(function (i) { return i.alt; });
  var out = document.createElement('pre');
  out.id = 'imgcheck';
  out.textContent = JSON.stringify({n: imgs.length, bad: bad, height: document.body.scrollHeight});
  document.body.appendChild(out);
});
</script>"""


def browser_check(html_path: Path, tmp_path: Path) -> dict:
    """Load ``html_path`` (plus the check script) in headless Chromium; return the check result."""
    page = tmp_path / "checked.html"
    page.write_text(html_path.read_text(encoding="utf-8").replace("</body>", CHECK + "</body>"), encoding="utf-8")
    cmd = [BROWSER, "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
           "--disable-background-networking", "--disable-component-update", "--disable-sync",
           f"--user-data-dir={tmp_path / 'profile'}", "--host-resolver-rules=MAP * ~NOTFOUND",
           "--virtual-time-budget=10000", "--dump-dom", page.as_uri()]
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
    found = re.search(r'<pre id="imgcheck">(.*?)</pre>', done.stdout, re.S)
    assert found, f"no check output (rc {done.returncode}); stderr tail: {done.stderr[-2000:]}"
    return json.loads(found.group(1).replace("&quot;", '"').replace("&amp;", "&"))


@pytest.fixture(scope="module")
def report_html(tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("browser_study")
    return report.render_report(**make_study(root, n_windows=20)).html


def test_every_figure_renders_in_chromium(report_html, tmp_path):
    result = browser_check(report_html, tmp_path)
    assert result["n"] == len(re.findall(r"<img ", report_html.read_text(encoding="utf-8"))) > 0
    assert result["bad"] == []
    assert result["height"] > 2000  # the page laid out, not an error page


def test_check_detects_a_broken_figure(report_html, tmp_path):
    """Negative control: a corrupt data URI must be reported, so the test above can fail."""
    html = report_html.read_text(encoding="utf-8")
    broken = tmp_path / "broken.html"
    broken.write_text(re.sub(r'src="data:image/png;base64,[^"]+"', 'src="data:image/png;base64,AAAA"', html, count=1),
                      encoding="utf-8")
    result = browser_check(broken, tmp_path)
    assert len(result["bad"]) == 1
