#!/usr/bin/env python3
"""Browser check of a ridesweep report: render it in headless Chromium, as a person would see it.

Usage: python3 tests/browser_check.py REPORT_HTML [--screenshot OUT.png] [--min-images N]

Checks, with Debian's Chromium (/usr/bin/chromium, or $CHROMIUM) and the standard library only:
  - the page has at least N images (default 1), and every <img> of it loaded (complete and naturalWidth > 0), read from the DOM by a probe
    script in a copy of the page beside it (same directory, so relative links resolve the same);
  - the page logs no console errors and no uncaught exceptions (Chromium's log on stderr, where
    any console message counts since the report has no script, and the probe's own
    window.onerror / console.error hooks);
  - the page has its sections (runs, modes, plots, time series, longest, study file);
  - a screenshot of the page is not blank: the PNG is decoded here (zlib, PNG filters) and must
    hold many colours and a fair share of non-background pixels.
Prints "browser_check: N passed, M failed" and exits non-zero on failure.
"""

import html
import json
import os
import re
import shutil
import struct
import subprocess
import sys
import tempfile
import zlib

FLAGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--disable-extensions",
    "--hide-scrollbars",
    "--allow-file-access-from-files",
]

PROBE = """<script>
(function () {
  var errors = [];
  window.addEventListener("error", function (e) {
    var t = e.target;
    errors.push("error: " + (e.message || (t && (t.currentSrc || t.src || t.href)) || "unknown"));
  }, true);
  var original = console.error;
  console.error = function () {
    errors.push("console.error: " + Array.prototype.join.call(arguments, " "));
    return original.apply(console, arguments);
  };
  window.addEventListener("load", function () {
    var images = Array.prototype.slice.call(document.images);
    var result = {
      title: document.title,
      images: images.length,
      broken: images.filter(function (i) { return !(i.complete && i.naturalWidth > 0); })
                    .map(function (i) { return i.alt || i.src.slice(0, 80); }),
      sizes: images.map(function (i) { return [i.naturalWidth, i.naturalHeight]; }),
      sections: Array.prototype.map.call(document.querySelectorAll("section[id]"),
                                         function (s) { return s.id; }),
      errors: errors,
    };
    var pre = document.createElement("pre");
    pre.id = "browser-check";
    pre.textContent = JSON.stringify(result);
    document.body.appendChild(pre);
  });
})();
</script>"""

SECTIONS = ["runs", "modes", "plots", "series", "longest", "study"]


def chromium():
    exe = os.environ.get("CHROMIUM") or shutil.which("chromium") or "/usr/bin/chromium"
    if not os.path.exists(exe):
        raise SystemExit(
            "browser_check: no Chromium at /usr/bin/chromium; install Debian's package "
            "(apt-get install -y chromium), as .ci/run does"
        )
    return exe


def run_chromium(exe, extra, url, timeout=120):
    profile = tempfile.mkdtemp(prefix="ridesweep-chromium-")
    try:
        cmd = [exe, *FLAGS, f"--user-data-dir={profile}", "--enable-logging=stderr", "--v=0",
               *extra, url]
        p = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)
        return p.returncode, p.stdout, p.stderr
    finally:
        shutil.rmtree(profile, ignore_errors=True)


def console_errors(stderr):
    """Lines of Chromium's log that report console messages, exceptions or failed loads.

    Chromium logs every console message as `INFO:CONSOLE` whatever its level; the report has
    no script, so any console message at all is a fault."""
    bad = []
    for line in stderr.splitlines():
        if ":CONSOLE" in line or "Uncaught" in line:
            bad.append(line.strip())
        elif "Failed to load resource" in line or "Not allowed to load local resource" in line:
            bad.append(line.strip())
    return bad


def png_pixels(path):
    """(width, height, channels, rows) of an 8-bit PNG, decoded with zlib and the PNG filters."""
    data = open(path, "rb").read()
    if data[:8] != b"\x89PNG\r\n\x1a\n":
        raise ValueError(f"{path}: not a PNG")
    pos, idat, ihdr = 8, [], None
    while pos < len(data):
        (length,) = struct.unpack(">I", data[pos:pos + 4])
        kind = data[pos + 4:pos + 8]
        body = data[pos + 8:pos + 8 + length]
        pos += 12 + length
        if kind == b"IHDR":
            ihdr = struct.unpack(">IIBBBBB", body)
        elif kind == b"IDAT":
            idat.append(body)
        elif kind == b"IEND":
            break
    width, height, depth, colour, _, _, interlace = ihdr
    channels = {0: 1, 2: 3, 4: 2, 6: 4}.get(colour)
    if depth != 8 or channels is None or interlace != 0:
        raise ValueError(f"{path}: unsupported PNG (depth {depth}, colour type {colour})")
    raw = zlib.decompress(b"".join(idat))
    stride = width * channels
    rows, prev, i = [], bytearray(stride), 0
    for _ in range(height):
        kind, line = raw[i], bytearray(raw[i + 1:i + 1 + stride])
        i += 1 + stride
        for x in range(stride):
            a = line[x - channels] if x >= channels else 0
            b = prev[x]
            c = prev[x - channels] if x >= channels else 0
            if kind == 1:
                line[x] = (line[x] + a) & 255
            elif kind == 2:
                line[x] = (line[x] + b) & 255
            elif kind == 3:
                line[x] = (line[x] + (a + b) // 2) & 255
            elif kind == 4:
                p = a + b - c
                pa, pb, pc = abs(p - a), abs(p - b), abs(p - c)
                pred = a if pa <= pb and pa <= pc else (b if pb <= pc else c)
                line[x] = (line[x] + pred) & 255
        rows.append(bytes(line))
        prev = line
    return width, height, channels, rows


def screenshot_stats(path):
    """Distinct colours and the share of pixels that differ from the most common colour."""
    width, height, channels, rows = png_pixels(path)
    counts = {}
    step = 2  # every other pixel of every other row is plenty
    for y in range(0, height, step):
        row = rows[y]
        for x in range(0, width * channels, channels * step):
            px = row[x:x + 3]
            counts[px] = counts.get(px, 0) + 1
    total = sum(counts.values())
    background = max(counts.values())
    return width, height, len(counts), 1.0 - background / total


def main():
    args = sys.argv[1:]
    if not args or args[0].startswith("-"):
        print(__doc__.strip().splitlines()[2], file=sys.stderr)
        return 2
    report = os.path.abspath(args[0])
    shot = None
    if "--screenshot" in args:
        shot = os.path.abspath(args[args.index("--screenshot") + 1])
    min_images = 1
    if "--min-images" in args:
        min_images = int(args[args.index("--min-images") + 1])
    if not os.path.isfile(report):
        raise SystemExit(f"browser_check: {report}: no such report; run `ridesweep report DIR`")
    exe = chromium()
    results = []

    def check(name, ok, detail=""):
        results.append(ok)
        print(f"{'ok  ' if ok else 'FAIL'} {name}" + (f": {detail}" if detail and not ok else ""))

    # 1. The probe: a copy of the page beside it, with the probe script first in <head>.
    page = open(report, encoding="utf-8").read()
    probe_path = os.path.join(os.path.dirname(report), ".browser-check.html")
    with open(probe_path, "w", encoding="utf-8") as f:
        f.write(page.replace("<head>", "<head>\n" + PROBE, 1))
    try:
        code, dom, log = run_chromium(
            exe, ["--dump-dom", "--virtual-time-budget=15000"], "file://" + probe_path)
    finally:
        os.remove(probe_path)
    m = re.search(r'<pre id="browser-check">(.*?)</pre>', dom, re.S)
    check("Chromium rendered the page", code == 0 and m is not None,
          f"exit {code}; stderr tail: {log[-800:]}")
    if m:
        probe = json.loads(html.unescape(m.group(1)))
        check(f"page has images ({probe['images']})", probe["images"] >= min_images,
              f"expected {min_images} at least")
        check("every image loaded (complete, naturalWidth > 0)", not probe["broken"],
              f"broken: {probe['broken']}")
        check("images are real pictures", all(w >= 400 and h >= 200 for w, h in probe["sizes"]),
              f"sizes {probe['sizes']}")
        missing = [s for s in SECTIONS if s not in probe["sections"]]
        check("page has every section", not missing, f"missing {missing}")
        check("no errors seen by the page's own hooks", not probe["errors"], str(probe["errors"]))
        check("title names the report", probe["title"].startswith("ridesweep report"),
              probe["title"])
    check("no console errors in Chromium's log (probe run)", not console_errors(log),
          "\n".join(console_errors(log)))

    # 2. The page itself, unchanged: console log and a screenshot.
    out_dir = tempfile.mkdtemp(prefix="ridesweep-shot-")
    png = shot or os.path.join(out_dir, "report.png")
    code, _, log = run_chromium(
        exe, [f"--screenshot={png}", "--window-size=1280,2200", "--virtual-time-budget=15000"],
        "file://" + report)
    check("no console errors in Chromium's log (report)", not console_errors(log),
          "\n".join(console_errors(log)))
    check("screenshot written", code == 0 and os.path.isfile(png), f"exit {code}: {log[-800:]}")
    if os.path.isfile(png):
        w, h, colours, share = screenshot_stats(png)
        check(f"screenshot is not blank ({w}x{h}, {colours} colours, "
              f"{100 * share:.1f}% non-background)", colours >= 50 and share >= 0.03,
              "looks blank")
    if not shot:
        shutil.rmtree(out_dir, ignore_errors=True)

    failed = results.count(False)
    print(f"browser_check: {len(results) - failed} passed, {failed} failed")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
