"""The budget report's HTML page in a real browser (headless Chromium, installed by make tools):
every image decodes to a non-zero size, the page raises no script or console error, its text
holds the headline figures of report.json, and a screenshot of it is a picture, not a blank."""

from __future__ import annotations

import json
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parent.parent

PROBE_HEAD = """<script>
window.__errs = [];
window.addEventListener('error', e => window.__errs.push('error: ' + (e.message || (e.target && e.target.src || '').slice(0, 40))), true);
const __ce = console.error;
console.error = (...a) => { window.__errs.push('console: ' + a.join(' ')); __ce(...a); };
</script>"""
PROBE_TAIL = """<script>
window.addEventListener('load', () => {
  const imgs = [...document.images].map(i => ({ok: i.complete && i.naturalWidth > 0 && i.naturalHeight > 0,
                                               w: i.naturalWidth, h: i.naturalHeight, alt: i.alt}));
  const d = document.createElement('pre');
  d.id = 'probe';
  d.textContent = JSON.stringify({imgs: imgs, errs: window.__errs, text: document.body.innerText.length});
  document.body.appendChild(d);
});
</script>"""


def chromium() -> str:
    exe = shutil.which("chromium") or shutil.which("chromium-browser")
    assert exe, "chromium is missing: make tools installs it (Debian package chromium)"
    return exe


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    out = tmp_path_factory.mktemp("report") / "r"
    r = subprocess.run([sys.executable, "-m", "pyharness", "budget", "two_spheres", "--width", "64", "--height", "48",
                        "--budget", "max_abs_lsb<=1", "--out", str(out)], cwd=ROOT, capture_output=True, text=True,
                       timeout=900)
    assert r.returncode == 0, r.stderr
    return out


def run_browser(args: list[str], timeout=120) -> subprocess.CompletedProcess:
    return subprocess.run([chromium(), "--headless", "--no-sandbox", "--disable-gpu", "--hide-scrollbars",
                           "--virtual-time-budget=10000", *args], capture_output=True, text=True, timeout=timeout)


def test_the_page_loads_whole_in_a_browser(report, tmp_path):
    page = (report / "report.html").read_text()
    assert "<head>" in page and "</body>" in page
    probe = page.replace("<head>", "<head>" + PROBE_HEAD, 1).replace("</body>", PROBE_TAIL + "</body>", 1)
    (tmp_path / "probe.html").write_text(probe)
    r = run_browser(["--dump-dom", (tmp_path / "probe.html").as_uri()])
    m = re.search(r'<pre id="probe">(.*?)</pre>', r.stdout, re.S)
    assert m, r.stderr[-2000:]
    res = json.loads(m.group(1).replace("&quot;", '"').replace("&amp;", "&"))
    rep = json.loads((report / "report.json").read_text())
    pngs = sorted(p.name for p in report.glob("*.png"))
    assert len(res["imgs"]) == len(pngs) >= 5
    assert all(i["ok"] for i in res["imgs"]), [i for i in res["imgs"] if not i["ok"]]
    assert res["errs"] == []
    # the headline figures, as the browser renders the text
    text = re.sub(r"<[^>]+>", " ", r.stdout)
    d = rep["runs"]["design"]
    assert f"Error budget: two_spheres (64x48)" in text
    assert f"shading error max {d['max_abs_lsb']} LSB" in text and f"RMS {d['rms_lsb']:.4f}" in text
    assert f"{rep['cost']['cycles_total']:,} cycles" in text
    assert "`" not in text.split("Provenance")[0].split("Budget:")[1][:60]  # no literal Markdown backticks
    assert "Provenance" in text and rep["provenance"]["version"] in text
    assert "Error map colours" in text and "covered by neither" in text


def test_a_screenshot_of_the_page_is_a_picture(report, tmp_path):
    from pyharness import images

    shot = tmp_path / "shot.png"
    r = run_browser([f"--screenshot={shot}", "--window-size=1200,2400", (report / "report.html").as_uri()])
    assert shot.is_file() and shot.stat().st_size > 10_000, r.stderr[-2000:]
    px = images.read_image(shot)
    assert px.shape[0] == 2400 and px.shape[1] == 1200
    # text, tables and pictures: many colours, and far from one flat page
    q = (np.asarray(px)[..., :3] * 255).astype(np.uint8).reshape(-1, 3)
    assert len(np.unique(q, axis=0)) > 200 and q.std() > 10
