"""Crack length against cycles for decks/fatigue-crack.peri, and its Paris slope.

Run with the Python that has VTK (Debian's python3-vtk9) on the run's output folder:
    /usr/bin/python3 docs/fatigue_crack.py out/fatigue-crack [--plane 30e-3] [--ratio 0.1]
        [--thickness 2e-3] [--svg docs/img/fatigue-crack.svg]

Crack length a: the notch's depth plus the cracked share of the ligament in each frame,
column by column along x: of the bonds across the crack plane that the two rows of
nodes beside it have (reference y = plane ± Δx/2; counted from the lattice and the
horizon, those through the notch left out), the share broken (the frames'
`broken_bonds`), times Δx, summed over the columns past the notch.

ΔK from the model's own compliance, so no handbook geometry factor enters: the energy
release rate at the peak is G = (1/B) |dU/da|, U the strain energy there (the history's
`strain_energy_J` at the frame's time; in a linear body under a fixed load U grows by
G B da as the crack grows, between fixed grips it falls by as much), and K = sqrt(E G),
E = 240 GPa for PMB's ν = 1/4 and k = 160 GPa (plane stress; the slope does not depend
on it); ΔK = (1 − R) K.

da/dN and dU/da are differences over frames whose crack lengths are at least two
spacings apart, from the first frame at the peak (the load history's end) to the last
whose crack is a horizon short of the far face (beyond, the ligament tears); the Paris
slope is the least-squares slope of log da/dN on log ΔK.
"""

import argparse
import csv
import glob
import math
import os
import xml.etree.ElementTree as ET

import numpy as np
import vtk
from vtk.util.numpy_support import vtk_to_numpy

p = argparse.ArgumentParser()
p.add_argument("out", help="the run's output folder (with history.csv and frames/)")
p.add_argument("--plane", type=float, default=30e-3, help="the crack plane's y [m]")
p.add_argument("--notch", type=float, default=4e-3, help="the notch's depth [m]")
p.add_argument("--dx", type=float, default=1e-3, help="the lattice spacing [m]")
p.add_argument("--horizon", type=float, default=3e-3, help="δ [m]")
p.add_argument("--width", type=float, default=20e-3, help="W, the plate's width [m]")
p.add_argument("--ratio", type=float, default=0.1, help="load ratio R")
p.add_argument("--thickness", type=float, default=2e-3, help="B [m]")
p.add_argument("--modulus", type=float, default=240e9, help="E [Pa]")
p.add_argument("--m", type=float, default=4.0, help="the bond law's exponent, for the plot")
p.add_argument("--svg", default=None, help="write a da/dN–ΔK plot here")
a = p.parse_args()

rows = list(csv.DictReader(open(os.path.join(a.out, "history.csv"))))
times = np.array([float(r["time_s"]) for r in rows])

# Each frame's time is the history row's it was written with (in blocks of cycles the
# clock goes on a period a cycle).
pvd = ET.parse(glob.glob(os.path.join(a.out, "frames", "*.pvd"))[0]).getroot()
files = [(float(d.get("timestep")), d.get("file")) for d in pvd.iter("DataSet") if d.get("part") == "0"]


def frame(path):
    r = vtk.vtkXMLUnstructuredGridReader()
    r.SetFileName(os.path.join(a.out, "frames", path))
    r.Update()
    g = r.GetOutput()
    y = vtk_to_numpy(g.GetPoints().GetData())
    pd = g.GetPointData()
    u = vtk_to_numpy(pd.GetArray("displacement"))
    return y - u, vtk_to_numpy(pd.GetArray("broken_bonds")).astype(float)


frames = [(t,) + frame(f) for t, f in files]
x_ref = frames[0][1]
# The bonds across the crack plane that a node beside it has (made: not through the
# notch), from the reference lattice and the horizon.
beside = np.abs(np.abs(x_ref[:, 1] - a.plane) - 0.5 * a.dx) < 0.25 * a.dx
below = x_ref[:, 1] < a.plane
across = np.zeros(len(x_ref))
for i in np.nonzero(beside)[0]:
    xi = x_ref[i]
    far = x_ref[below != below[i]]
    d = far - xi
    near = np.sum(d * d, axis=1) <= (a.horizon + 1e-9) ** 2
    # Where each bond crosses the plane, along x; those inside the notch were cut.
    t = (a.plane - xi[1]) / d[near, 1]
    xc = xi[0] + t * d[near, 0]
    across[i] = np.count_nonzero(xc >= a.notch)
columns = np.unique(np.floor(x_ref[beside, 0] / a.dx).astype(int))
columns = columns[(columns + 0.5) * a.dx > a.notch]
in_column = {c: beside & (np.floor(x_ref[:, 0] / a.dx).astype(int) == c) for c in columns}
points = []
start = min(t for t, r in zip(times, rows) if float(r["strain_energy_J"]) > 0 and t > 0)
for t, _, broken in frames:
    cut = sum(min(1.0, broken[k].sum() / across[k].sum()) for k in in_column.values())
    r = rows[int(np.argmin(np.abs(times - t)))]
    points.append((float(r["cycles"]), a.notch + cut * a.dx, float(r["strain_energy_J"])))
    if t < start:
        points.pop()

print("cycles, crack length [mm], strain energy at the peak [J]")
for n, l, u in points:
    print(f"{n:9.0f}  {1e3 * l:6.2f}  {u:.5e}")

# Differences over frames at least two spacings apart in a, short of the far face.
grown = [q for q in points if q[1] <= a.width - a.horizon]
paris = []
i = 0
while i < len(grown):
    j = i + 1
    while j < len(grown) and grown[j][1] - grown[i][1] < 2 * a.dx:
        j += 1
    if j >= len(grown):
        break
    (n0, a0, u0), (n1, a1, u1) = grown[i], grown[j]
    if n1 > n0:
        g = abs(u1 - u0) / (a1 - a0) / a.thickness
        if g > 0:
            dk = (1 - a.ratio) * math.sqrt(a.modulus * g)
            paris.append((0.5 * (a0 + a1), (a1 - a0) / (n1 - n0), dk))
    i = j

print("\nmid crack length [mm], da/dN [m/cycle], ΔK [MPa m^0.5]")
for l, rate, dk in paris:
    print(f"{1e3 * l:6.2f}  {rate:.4e}  {dk / 1e6:.3f}")
if len(paris) >= 3:
    x = np.log([q[2] for q in paris])
    y = np.log([q[1] for q in paris])
    slope, icept = np.polyfit(x, y, 1)
    print(f"\nParis slope d log(da/dN) / d log ΔK = {slope:.2f} over {len(paris)} intervals")
    if a.svg:
        w, h, pad = 420, 300, 50
        lx, ly = (x.min(), x.max()), (y.min(), y.max())
        sx = lambda v: pad + (v - lx[0]) / (lx[1] - lx[0] or 1) * (w - 2 * pad)
        sy = lambda v: h - pad - (v - ly[0]) / (ly[1] - ly[0] or 1) * (h - 2 * pad)
        dots = "".join(f'<circle cx="{sx(u):.1f}" cy="{sy(v):.1f}" r="3" fill="#c33"/>' for u, v in zip(x, y))
        fit = f'<line x1="{sx(lx[0]):.1f}" y1="{sy(slope * lx[0] + icept):.1f}" x2="{sx(lx[1]):.1f}" y2="{sy(slope * lx[1] + icept):.1f}" stroke="#333"/>'
        text = (f'<text x="{pad}" y="20" font-size="13">da/dN against ΔK (log–log): slope {slope:.2f}, bond law m = {a.m:g}</text>'
                f'<text x="{w / 2 - 50}" y="{h - 12}" font-size="12">ΔK [MPa m^½]</text>'
                f'<text x="{pad}" y="{h - pad + 15}" font-size="11">{math.exp(lx[0]) / 1e6:.1f}</text>'
                f'<text x="{w - pad - 20}" y="{h - pad + 15}" font-size="11">{math.exp(lx[1]) / 1e6:.1f}</text>'
                f'<text x="4" y="{h - pad}" font-size="11">{math.exp(ly[0]):.1e}</text>'
                f'<text x="4" y="{pad + 4}" font-size="11">{math.exp(ly[1]):.1e}</text>'
                f'<text x="4" y="{h / 2}" font-size="12">da/dN [m]</text>')
        frame_box = f'<rect x="{pad}" y="{pad}" width="{w - 2 * pad}" height="{h - 2 * pad}" fill="none" stroke="#999"/>'
        with open(a.svg, "w") as f:
            f.write(f'<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}">'
                    f'<rect width="100%" height="100%" fill="white"/>{frame_box}{fit}{dots}{text}</svg>\n')
