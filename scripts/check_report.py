"""Checks a rendered `bumpsweep report` (run by scripts/ci-report.sh).

    python3 check_report.py SCREENSHOT.png DOM.html EXPECTED_ROWS [--space] [--sampled] [--sensitivity]

The screenshot must not be blank (several colours, a few per cent of ink,
coloured lines). The DOM (dumped by headless Chromium after rendering) must
hold:

- the height-selection table with one row per configuration;
- every figure with drawn SVG content, as many as the page declares;
- the signal figure (one panel per configuration) with the sensor threshold
  and threshold x signal_margin lines;
- the recommended, useful, lift-off and limit heights drawn as markers in
  their colours on every panel that declares them (data-marks), and the
  recommended height on every panel of the moment on the limit's basis;
- the provenance in the input's words (`exact`, `unilateral`,
  `mode-acceleration`), no Rust debug names (`ModeAcceleration`, ...);
- with --space (a space-model run): the per-girder section, with one table
  row and one panel per configuration, naming the governing girder.

With --sampled (a sampled run: EXPECTED_ROWS is then the number of rows of
robust.parquet, the configurations of the other axes) the page has no
per-sample table but a note, and the robust section: one statement per
configuration, its quantile table, and the limit-height, lift-off and signal
distributions, each with the robust recommended height drawn (green
vertical line, labelled) and the samples beyond the bracket counted. With
--sensitivity, the Sobol' bars: per panel two bars and two whiskers per
parameter, with their values in text.
"""
import re
import struct
import sys
import zlib


def png_pixels(path):
    data = open(path, "rb").read()
    assert data[:8] == b"\x89PNG\r\n\x1a\n", "not a PNG"
    pos, idat, w = 8, b"", 0
    while pos < len(data):
        n, kind = struct.unpack(">I4s", data[pos : pos + 8])
        body = data[pos + 8 : pos + 8 + n]
        if kind == b"IHDR":
            w, h, depth, ctype = struct.unpack(">IIBB", body[:10])
            assert depth == 8 and ctype in (2, 6), f"colour type {ctype}, depth {depth}"
            bpp = 3 if ctype == 2 else 4
        elif kind == b"IDAT":
            idat += body
        pos += 12 + n
    raw = zlib.decompress(idat)
    stride = w * bpp
    prev = bytearray(stride)
    rows = []
    for r in range(h):
        f = raw[r * (stride + 1)]
        line = bytearray(raw[r * (stride + 1) + 1 : (r + 1) * (stride + 1)])
        for i in range(stride):
            a = line[i - bpp] if i >= bpp else 0
            b = prev[i]
            c = prev[i - bpp] if i >= bpp else 0
            if f == 1:
                line[i] = (line[i] + a) & 255
            elif f == 2:
                line[i] = (line[i] + b) & 255
            elif f == 3:
                line[i] = (line[i] + (a + b) // 2) & 255
            elif f == 4:
                p = a + b - c
                pa, pb, pc = abs(p - a), abs(p - b), abs(p - c)
                line[i] = (line[i] + (a if pa <= pb and pa <= pc else b if pb <= pc else c)) & 255
        rows.append(bytes(line))
        prev = line
    return w, h, bpp, rows


args = [a for a in sys.argv[1:] if not a.startswith("--")]
space = "--space" in sys.argv
sampled_run = "--sampled" in sys.argv
sensitivity = "--sensitivity" in sys.argv
shot, dom_path, expected = args[0], args[1], int(args[2])
w, h, bpp, rows = png_pixels(shot)
colours, ink, coloured = set(), 0, 0
for row in rows[::2]:
    for x in range(0, w * bpp, 2 * bpp):
        px = row[x : x + 3]
        colours.add(px)
        if px != b"\xff\xff\xff":
            ink += 1
        if abs(px[0] - px[2]) > 60 or abs(px[1] - px[2]) > 60:
            coloured += 1
sampled = (len(rows[::2])) * len(range(0, w * bpp, 2 * bpp))
print(f"screenshot {w}x{h}: {len(colours)} colours, {100 * ink / sampled:.1f} % ink, {coloured} coloured samples")
assert len(colours) >= 8 and ink / sampled > 0.02 and coloured > 200, "the screenshot looks blank"

dom = open(dom_path, encoding="utf-8").read()
rows_found = len(re.findall(r'<tr class="config"', dom))
table_rows = 0 if sampled_run else expected
print(f"height-selection table: {rows_found} rows (expected {table_rows})")
assert rows_found == table_rows, f"{rows_found} table rows, expected {table_rows}"
figures = re.findall(r'<figure class="fig[^"]*"[^>]*>(.*?)</figure>', dom, re.S)
declared = int(re.search(r'data-figures="(\d+)"', dom).group(1))
assert figures and len(figures) == declared, f"{len(figures)} figures in the DOM, {declared} declared"
for i, f in enumerate(figures):
    drawn_here = "<polyline" in f or 'class="cell"' in f or 'class="bar"' in f
    assert "<svg" in f and drawn_here, f"figure {i + 1} has nothing drawn"
print(f"{len(figures)} figures, each with drawn content")

MARKS = {"recommended": "#1A9850", "useful": "#2166AC", "liftoff": "#E08214", "limit": "#C01C1C"}


def check_sampled():
    """The robust section of a sampled run, and its sensitivity bars if asked."""
    assert 'id="per-sample"' in dom, "a sampled run without the note on its per-sample rows"
    assert 'id="robust"' in dom and "Robust heights (sampled run)" in dom, "no robust section"
    statements = re.findall(r'<p class="statement"[^>]*><b>([^<]+)</b>', dom)
    assert len(statements) == expected, f"{len(statements)} statements, expected {expected}"
    assert all(re.match(r"(\d+\.\d cm|no robust height)", s) for s in statements), statements
    tables = dom.count('<table class="robust-table">')
    assert tables == expected, f"{tables} quantile tables, expected {expected}"
    figs = re.findall(r'<figure class="fig robust-fig"([^>]*)>(.*?)</figure>', dom, re.S)
    assert len(figs) >= expected, f"{len(figs)} distribution figures for {expected} configurations"
    for attrs, svg in figs:
        q = re.search(r'data-quantity="([^"]+)"', attrs).group(1)
        rec = re.search(r'data-recommended-cm="([^"]*)"', attrs).group(1)
        n = int(re.search(r'data-samples="(\d+)"', attrs).group(1))
        beyond = int(re.search(r'data-beyond="(\d+)"', attrs).group(1))
        if rec:
            assert "recommended" in attrs and f'stroke="{MARKS["recommended"]}"' in svg, f"{q}: no recommended line"
            assert f"{float(rec):.1f} cm" in svg, f"{q}: the recommended line is not labelled"
        if beyond:
            assert f"{beyond} of {n} beyond" in svg, f"{q}: the samples beyond the bracket are not counted"
        else:
            assert f"all {n} samples within the bracket" in svg, f"{q}: the bracket not stated"
    print(f"robust section: {len(statements)} statements, {len(figs)} distributions with the recommended height")
    if sensitivity:
        bars = re.findall(r'<figure class="fig sensitivity-fig"[^>]*>(.*?)</figure>', dom, re.S)
        assert bars, "no sensitivity bars"
        for svg in bars:
            n = svg.count('class="bar"')
            assert n > 0 and n % 2 == 0 and svg.count('class="whisker"') == n, "a panel's bars without whiskers"
            assert len(re.findall(r"S1 -?\d\.\d\d ± \d\.\d\d", svg)) == n // 2, "a panel's S1 values not in text"
        print(f"sensitivity: {len(bars)} panels of S1 and ST bars with their intervals")


if sampled_run:
    check_sampled()


def grid(name):
    """The panels of the grid `name`: (data-marks, svg) pairs."""
    m = re.search(r'id="' + name + r'"(.*?)</div>', dom, re.S)
    assert m, f"no #{name}"
    return re.findall(r'<figure class="fig panel"[^>]*data-marks="([^"]*)"[^>]*>(.*?)</figure>', m.group(1), re.S)


if sampled_run:
    # Envelopes over the samples carry no per-configuration markers (a limit-only directory has no curves).
    signal, peaks, expected = [], [], 0
else:
    signal, peaks = grid("signal-grid"), grid("peaks-grid")
assert len(signal) == expected and len(peaks) == expected, f"{len(signal)} signal and {len(peaks)} moment panels"
drawn = 0
# A configuration without a recommended height (the signal never reaches its
# threshold below the caps) says "none" in the table's `by` column: its
# panels carry no recommended marker, and only those.
no_height = dom.count('<td class="l">none</td>')
for name, panels in (("signal", signal), ("moment", peaks)):
    without = sum("recommended" not in marks for marks, _ in panels)
    assert without == no_height, f"{without} {name} panels without a recommended height, {no_height} rows say none"
    for marks, svg in panels:
        if "recommended" not in marks:
            continue
        assert f'stroke="{MARKS["recommended"]}"' in svg, f"a {name} panel without the recommended marker drawn"
        # A marker beyond the plotted heights is named in the subtitle, not drawn: count those drawn.
        drawn += sum(f'stroke="{MARKS[m]}"' in svg for m in marks.split())
for _, svg in signal:
    assert "threshold" in svg and "2× threshold" in svg, "a signal panel without its threshold lines"
print(f"signal: {len(signal)} panels with the threshold lines; {drawn} markers drawn on the curves")

prov = re.search(r'<table id="provenance">(.*?)</table>', dom, re.S).group(1)
for word in ("solver.method = exact", "solver.contact = unilateral", "solver.moment = mode-acceleration"):
    assert word in prov, f"the provenance lacks `{word}`"
for debug in ("ModeAcceleration", "Unilateral", "Bilateral", "Exact", "Rk4", "method=", "studied girder"):
    assert debug not in prov, f"a Rust debug name in the provenance: {debug}"
print("provenance in the input's words")

assert f'data-space="{"true" if space else "false"}"' in dom, "the page does not know which model it shows"
if space:
    assert 'id="girders"' in dom and "not part of this" not in dom, "no per-girder section"
    girder_rows = len(re.findall(r'<tr class="girder-row"', dom))
    panels = grid("girders-grid")
    assert girder_rows == expected and len(panels) == expected, f"{girder_rows} girder rows, {len(panels)} panels"
    assert all(re.search(r"girder \d+ governs", svg) for _, svg in panels), "a panel without its governing girder"
    print(f"per-girder section: {girder_rows} rows, {len(panels)} panels naming the governing girder")
