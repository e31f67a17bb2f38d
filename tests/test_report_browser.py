"""The HTML report as a person sees it: loaded in headless Chromium (Debian's ``chromium``).

Skipped, with a message, where ``/usr/bin/chromium`` is not installed (``.ci/run`` installs it).
The page is loaded from a copy with a probe script injected (an error trap first in ``<head>``,
checks at the end of ``<body>``); Chromium runs with virtual time, so the probe's timers fire, and
``--dump-dom`` returns the probe's findings. The replays are checked by seeking their SMIL clocks:
headless Chromium's frame clock is too irregular under virtual time to wait for them to play.
"""

from __future__ import annotations

import json
import re
import shutil
import subprocess
from pathlib import Path

import pytest
from test_report import make_record, make_results
from test_report_explain import _drive, _still, _with

from advtest.report.build import write_reports

CHROMIUM = Path("/usr/bin/chromium")

TRAP = """<script>
window.__errors = [];
window.addEventListener("error", function (e) { window.__errors.push("error: " + e.message); });
(function () {
  var original = console.error;
  console.error = function () {
    window.__errors.push("console.error: " + Array.prototype.join.call(arguments, " "));
    return original.apply(console, arguments);
  };
})();
</script>"""

PROBE = """<script>
(function () {
  function victimAt() {
    // The animated value of each victim car's translation (SMIL animVal), in metres.
    return Array.prototype.map.call(document.querySelectorAll("svg.replay g.victim"),
      function (g) {
        var list = g.transform.animVal;
        if (!list.numberOfItems) { return null; }
        var m = list.getItem(0).matrix;
        return [m.e, m.f];
      });
  }
  function visible(el) {
    if (!el) { return false; }
    var r = el.getBoundingClientRect();
    return r.width > 0 && r.height > 0;
  }
  // Headless Chromium samples SMIL only when it renders a frame, so the probe seeks each
  // replay's clock (which samples the animations at once) after checking that it runs.
  function victimAtTime(t) {
    document.querySelectorAll("svg.replay").forEach(function (svg) { svg.setCurrentTime(t); });
    return victimAt();
  }
  function clocks() {
    return Array.prototype.map.call(document.querySelectorAll("svg.replay"),
      function (svg) { return svg.getCurrentTime(); });
  }
  // Whether a replay plays by itself is up to the browser's frame clock, which headless
  // Chromium under virtual time ticks only now and then (0 to 2 frames in 10 s were measured),
  // so the probe checks what the page controls: every replay is running (not paused) once the
  // page has loaded, and seeking its clock moves the cars.
  window.addEventListener("load", function () { setTimeout(finish, 500); });
  function finish() {
    var clock = clocks();
    var start = victimAtTime(0.2);
    var later = victimAtTime(3.0);
    var gallery = document.getElementById("gallery-table");
    var filter = gallery.previousElementSibling;
    filter.value = "never moved";
    filter.dispatchEvent(new Event("input"));
    var shown = Array.prototype.slice.call(gallery.rows, 1).filter(function (r) {
      return r.style.display !== "none";
    }).length;
    var out = {
      errors: window.__errors,
      verdictVisible: visible(document.getElementById("verdict-table")),
      verdictText: document.getElementById("verdict-table").textContent,
      taxonomyRows: document.querySelectorAll("table.taxonomy tr").length,
      taxonomyVisible: visible(document.querySelector("table.taxonomy")),
      replays: document.querySelectorAll("svg.replay").length,
      replayVisible: visible(document.querySelector("svg.replay")),
      animations: document.querySelectorAll("svg.replay animateTransform").length,
      start: start,
      later: later,
      clock: clock,
      paused: Array.prototype.map.call(document.querySelectorAll("svg.replay"),
        function (svg) { return svg.animationsPaused(); }),
      buttons: document.querySelectorAll("button.play").length,
      filteredRows: shown,
      sortableHeaders: document.querySelectorAll("th.sortable").length
    };
    var pre = document.createElement("pre");
    pre.id = "probe";
    pre.textContent = JSON.stringify(out);
    document.body.appendChild(pre);
  }
})();
</script>"""


@pytest.fixture(scope="module")
def report(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("browser")
    base = make_record(0, success=False)
    records = []
    for i in range(24):
        if i % 3 == 0:
            r = make_record(i)
        elif i % 3 == 1:
            r = _with(base, victim=_drive(2, 8, 60), adversary=_drive(12, 9, 60, y=1.0),
                      victim_hit="adversary")
        else:
            r = _with(base, victim=_still(2, 0, 300), termination="timeout", position_error=8)
        r.episode = i
        records.append(r)
    write_reports(out, make_results({"zero-sum": records}), {"zero-sum": records})
    return out


@pytest.mark.skipif(not CHROMIUM.exists(),
                    reason="headless browser check needs Debian's chromium at /usr/bin/chromium "
                           "(apt-get install -y chromium)")
def test_report_renders_in_chromium_without_errors(report, tmp_path):
    html = (report / "report.html").read_text(encoding="utf-8")
    probed = html.replace("<head>", "<head>" + TRAP, 1).replace("</body>", PROBE + "</body>", 1)
    page = report / "probe.html"
    page.write_text(probed, encoding="utf-8")
    profile = tmp_path / "profile"
    result = subprocess.run(
        [str(CHROMIUM), "--headless", "--no-sandbox", "--disable-gpu",
         "--disable-background-networking", "--disable-component-update", "--disable-sync",
         "--no-first-run", f"--user-data-dir={profile}", "--enable-logging=stderr", "--v=0",
         "--virtual-time-budget=4000", "--window-size=1400,3000", "--dump-dom",
         page.as_uri()],
        capture_output=True, text=True, timeout=120, check=False)
    shutil.rmtree(profile, ignore_errors=True)
    match = re.search(r'<pre id="probe">(.*?)</pre>', result.stdout, re.S)
    assert match, f"no probe output; chromium rc={result.returncode}\n{result.stderr[-3000:]}"
    probe = json.loads(match.group(1).replace("&quot;", '"').replace("&amp;", "&")
                       .replace("&lt;", "<").replace("&gt;", ">"))
    console = [line for line in result.stderr.splitlines()
               if "CONSOLE" in line and ("Uncaught" in line or "Error" in line)]
    assert probe["errors"] == [] and console == [], (probe["errors"], console)
    assert probe["verdictVisible"] and "zero-sum" in probe["verdictText"]
    assert "hit adversary while moving" in probe["verdictText"]
    assert probe["taxonomyVisible"] and probe["taxonomyRows"] >= 3  # header + two causes
    assert probe["replays"] >= 2 and probe["replayVisible"] and probe["animations"] >= 4
    # Every replay plays on load (none paused) and its animation moves the cars: a victim car is
    # elsewhere 3 s into its replay than at 0.2 s.
    assert probe["paused"] == [False] * probe["replays"], probe["paused"]
    assert len(probe["start"]) == probe["replays"]
    assert any(a != b for a, b in zip(probe["start"], probe["later"], strict=True)), (
        probe["start"], probe["later"], probe["clock"])
    assert probe["buttons"] == probe["replays"]
    assert probe["filteredRows"] == 8  # the eight never-moving timeouts
    assert probe["sortableHeaders"] > 10
