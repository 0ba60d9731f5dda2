"""Renders a peri frame (.vtu) as points coloured by damage, for docs/validation.md.

Run with ParaView's Python under a virtual display:
    xvfb-run -a pvpython docs/render.py FRAME.vtu OUT.png [--view x|y|z|iso]
        [--section W] [--within X0 Y0 Z0 X1 Y1 Z1] [--damage-above D] [--damage-below D]
        [--warp F] [--size W H]

--section W keeps the nodes with |y| <= W/2 [m] (a cross-section through the axis);
--within keeps those inside the box [m] (the body, without debris that flew far);
--damage-above keeps damaged nodes only; --damage-below drops detached ones; --warp
moves nodes by F times their displacement.
"""

import argparse

from paraview.simple import (
    Clip, ColorBy, GetActiveViewOrCreate, GetColorTransferFunction, GetScalarBar,
    OpenDataFile,
    SaveScreenshot, Show, Threshold, WarpByVector,
)

p = argparse.ArgumentParser()
p.add_argument("frame")
p.add_argument("out")
p.add_argument("--view", default="iso")
p.add_argument("--section", type=float, default=None)
p.add_argument("--within", type=float, nargs=6, default=None)
p.add_argument("--damage-above", type=float, default=None)
p.add_argument("--damage-below", type=float, default=None)
p.add_argument("--warp", type=float, default=None)
p.add_argument("--size", type=int, nargs=2, default=[900, 560])
p.add_argument("--point-size", type=float, default=3.0)
a = p.parse_args()

src = OpenDataFile(a.frame)
if a.warp:
    src = WarpByVector(Input=src, Vectors=["POINTS", "displacement"], ScaleFactor=a.warp)
if a.section is not None:
    # Nodes with |y| <= W/2: a slab through the axis, one layer thick for W = dx.
    for sign in (1, -1):
        src = Clip(Input=src, ClipType="Plane", Crinkleclip=1)
        src.ClipType.Normal = [0, sign, 0]
        src.ClipType.Origin = [0, sign * a.section / 2, 0]
if a.within is not None:
    lo, hi = a.within[:3], a.within[3:]
    for axis in range(3):
        for sign, at in ((1, lo[axis]), (-1, hi[axis])):
            normal = [0, 0, 0]
            normal[axis] = -sign
            src = Clip(Input=src, ClipType="Plane", Crinkleclip=1)
            src.ClipType.Normal = normal
            src.ClipType.Origin = [at if k == axis else 0 for k in range(3)]
if a.damage_above is not None or a.damage_below is not None:
    src = Threshold(Input=src, Scalars=["POINTS", "damage"])
    src.LowerThreshold = a.damage_above if a.damage_above is not None else 0.0
    src.UpperThreshold = a.damage_below if a.damage_below is not None else 1.0

view = GetActiveViewOrCreate("RenderView")
view.ViewSize = a.size
view.OrientationAxesVisibility = 1
view.Background = [1, 1, 1]
try:
    view.UseColorPaletteForBackground = 0
except AttributeError:
    pass
d = Show(src, view)
d.SetRepresentationType("Points")
d.PointSize = a.point_size
ColorBy(d, ("POINTS", "damage"))
lut = GetColorTransferFunction("damage")
lut.ApplyPreset("Jet", True)
lut.RescaleTransferFunction(0.0, 1.0)
d.SetScalarBarVisibility(view, True)
bar = GetScalarBar(lut, view)
bar.Title = "damage"
bar.ComponentTitle = ""
bar.TitleColor = [0, 0, 0]
bar.LabelColor = [0, 0, 0]

directions = {
    "x": ([1, 0, 0], [0, 0, 1]),
    "y": ([0, -1, 0], [0, 0, 1]),
    "z": ([0, 0, 1], [0, 1, 0]),
    "iso": ([1, -1, 0.8], [0, 0, 1]),
}
direction, up = directions[a.view]
view.CameraParallelProjection = 1
view.Update()
view.CameraFocalPoint = [0, 0, 0]
view.CameraPosition = direction
view.CameraViewUp = up
view.ResetCamera(False)
SaveScreenshot(a.out, view, ImageResolution=a.size)
