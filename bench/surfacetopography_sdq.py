"""SurfaceTopography's rms gradient of a scan with undefined points, both ways it can take the
forward differences, for the sample tests (`tests/samples.rs`: the X3P test and `ON_THE_GRID`).

SurfaceTopography 1.27 cannot read the sample X3P (it stops at the empty <Offset/>), so its
heights are decoded here as its MANIFEST.json says: main.xml + bindata/data.bin, float32,
(SizeY, SizeX) row-major, transposed to (nx, ny), NaN = undefined. Any other file is read with
SurfaceTopography's own reader, its masked points set to NaN (its 'disable' derivative reads the
data under a mask). Then plane-levelled.

  interpolation='linear'  (its default) evaluates every stencil point through a bilinear
                          interpolator; a NaN in a neighbouring cell poisons defined
                          differences too (MANIFEST.json's value);
  interpolation='disable' takes the differences on the grid itself, every one whose two
                          points are defined (asperity's definition).

Run: bench/.venv/bin/python bench/surfacetopography_sdq.py [FILE]
(bench/.venv is made by `bash bench/compare`, or `pip install surfacetopography`).
"""
import re
import sys
import zipfile

import numpy as np
import SurfaceTopography as ST


def number(xml, tag, scope=None):
    text = xml if scope is None else re.search(rf"<{scope}>.*?</{scope}>", xml, re.S).group(0)
    return float(re.search(rf"<{tag}>([^<]+)</{tag}>", text).group(1))


def x3p_heights(path):
    """The heights (nx, ny) and physical size of an X3P file, NaN = undefined."""
    archive = zipfile.ZipFile(path)
    entries = archive.namelist()
    xml = archive.read(next(n for n in entries if n.endswith("main.xml"))).decode()
    sx, sy = int(number(xml, "SizeX")), int(number(xml, "SizeY"))
    dx, dy = number(xml, "Increment", "CX"), number(xml, "Increment", "CY")
    raw = np.frombuffer(archive.read(next(n for n in entries if n.endswith("data.bin"))), dtype="<f4")
    return raw.astype(float).reshape(sy, sx).T, (sx * dx, sy * dy)


def read_heights(path):
    """The heights (nx, ny) and physical size SurfaceTopography reads, NaN = undefined."""
    read = ST.open_topography(path).topography()
    heights = np.ma.getdata(read.heights()).astype(float).copy()
    heights[np.ma.getmaskarray(read.heights())] = np.nan
    return heights, read.physical_sizes


path = sys.argv[1] if len(sys.argv) > 1 else "../shared/samples/x3ptools__sample-land_6ef46c1.x3p"
heights, size = x3p_heights(path) if path.endswith(".x3p") else read_heights(path)
surface = ST.Topography(np.ma.masked_invalid(heights), size, periodic=False).detrend("height")
print(f"{path}: {heights.shape[0]} x {heights.shape[1]}, {int(np.sum(np.isnan(heights)))} undefined points")
for interpolation in ("linear", "disable"):
    gx, gy = (np.ma.masked_invalid(g) for g in surface.derivative(1, interpolation=interpolation))
    nx, ny = min(gx.shape[0], gy.shape[0]), min(gx.shape[1], gy.shape[1])
    squares = gx[:nx, :ny] ** 2 + gy[:nx, :ny] ** 2
    print(f"interpolation={interpolation!r}: {squares.count()} differences, Sdq {float(np.sqrt(squares.mean())):.16g}")
