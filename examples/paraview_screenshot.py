"""A picture of a kcview ParaView export, rendered by ParaView without a window.

    pvbatch examples/paraview_screenshot.py SERIES.pvd OUT.png [FIELD] [WIDTH HEIGHT]

Opens the `.pvd` time series that `kcview scenario ... --vtu DIR` writes, goes to its last
time, colours the cells' points by FIELD (default `plastic_strain`) with a colour bar, looks
at the body from an oblique angle and saves OUT.png (default 1200 × 800). On a machine
without a display, run it under a virtual one: `xvfb-run -a pvbatch ...`.
"""

import sys

from paraview.simple import (
    ColorBy,
    GetAnimationScene,
    GetScalarBar,
    GetColorTransferFunction,
    PVDReader,
    Render,
    SaveScreenshot,
    Show,
    CreateView,
)

if len(sys.argv) < 3:
    sys.exit(__doc__)
pvd, png = sys.argv[1], sys.argv[2]
field = sys.argv[3] if len(sys.argv) > 3 else "plastic_strain"
size = [int(sys.argv[4]), int(sys.argv[5])] if len(sys.argv) > 5 else [1200, 800]

reader = PVDReader(FileName=pvd)
scene = GetAnimationScene()
scene.UpdateAnimationUsingDataTimeSteps()
scene.AnimationTime = reader.TimestepValues[-1] if reader.TimestepValues else 0.0

view = CreateView("RenderView")
view.ViewSize = size
if hasattr(view, "UseColorPaletteForBackground"):
    view.UseColorPaletteForBackground = 0
view.Background = [1.0, 1.0, 1.0]
view.OrientationAxesVisibility = 1
display = Show(reader, view)
display.SetRepresentationType("Surface With Edges")
display.EdgeColor = [0.2, 0.2, 0.2]
# The vertex cells (free debris) as visible dots.
display.PointSize = 5.0
display.RenderPointsAsSpheres = 1
ColorBy(display, ("POINTS", field))
display.RescaleTransferFunctionToDataRange(False, True)
lut = GetColorTransferFunction(field)
lut.ApplyPreset("Turbo", True)
bar = GetScalarBar(lut, view)
bar.Title = field
bar.ComponentTitle = ""
bar.TitleColor = [0.0, 0.0, 0.0]
bar.LabelColor = [0.0, 0.0, 0.0]
display.SetScalarBarVisibility(view, True)

view.CameraPosition = [1.0, -1.6, 0.9]
view.CameraFocalPoint = [0.0, 0.0, 0.0]
view.CameraViewUp = [0.0, 0.0, 1.0]
view.ResetCamera()
view.GetActiveCamera().Dolly(1.5)
Render(view)
SaveScreenshot(png, view, ImageResolution=size)
print(f"{png}: {field} at t = {scene.AnimationTime:e} s")
