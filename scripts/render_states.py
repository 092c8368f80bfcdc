#!/usr/bin/python3
"""Renders a direct shear test's micro-scale states from its VTK files, headless, with VTK itself: per
state a picture of the beads (spheres glyphed by radius, coloured by speed, side view) with the walls,
and one of the contact network (lines coloured by normal force). The same pipeline as the ParaView
recipe in docs/paraview.md.

    scripts/render_states.py RUN/test_200kPa/micro [--states O,C,E] [--out DIR]

Debian's VTK renders through X: without a display the script runs itself again under xvfb-run (the
xvfb package, installed by scripts/install-deps.sh).
"""

import argparse
import os
import pathlib
import shutil
import sys


def rerun_under_xvfb():
    if os.environ.get("DISPLAY") or os.environ.get("SIGRAN_UNDER_XVFB"):
        return
    xvfb = shutil.which("xvfb-run")
    if not xvfb:
        sys.exit("render_states.py: no display and no xvfb-run (Debian package xvfb)")
    os.environ["SIGRAN_UNDER_XVFB"] = "1"
    os.execv(xvfb, [xvfb, "-a", "-s", "-screen 0 1280x1024x24", sys.executable] + sys.argv)


def reader(path):
    import vtk
    r = vtk.vtkXMLPolyDataReader()
    r.SetFileName(str(path))
    r.Update()
    if r.GetOutput().GetNumberOfPoints() == 0:
        raise SystemExit("render_states.py: %s: no points" % path)
    return r


def render(actors, out, view_up=(0, 0, 1), bar=None):
    import vtk
    ren = vtk.vtkRenderer()
    ren.SetBackground(1, 1, 1)
    for a in actors:
        ren.AddActor(a)
    if bar is not None:
        ren.AddActor2D(bar)
    win = vtk.vtkRenderWindow()
    win.SetOffScreenRendering(1)
    win.SetSize(1200, 800)
    win.AddRenderer(ren)
    cam = ren.GetActiveCamera()
    cam.SetPosition(0, -1, 0)  # looking along +y: x to the right, z up, the shear plane horizontal
    cam.SetFocalPoint(0, 0, 0)
    cam.SetViewUp(*view_up)
    ren.ResetCamera()
    cam.Zoom(1.3)
    win.Render()
    grab = vtk.vtkWindowToImageFilter()
    grab.SetInput(win)
    grab.Update()
    png = vtk.vtkPNGWriter()
    png.SetFileName(str(out))
    png.SetInputConnection(grab.GetOutputPort())
    png.Write()


def scalar_bar(lut, title):
    import vtk
    b = vtk.vtkScalarBarActor()
    b.SetLookupTable(lut)
    b.SetTitle(title)
    b.SetNumberOfLabels(4)
    b.GetTitleTextProperty().SetColor(0, 0, 0)
    b.GetLabelTextProperty().SetColor(0, 0, 0)
    b.SetWidth(0.08)
    return b


def beads(micro, state, out):
    import vtk
    r = reader(micro / ("particles_%s.vtp" % state))
    data = r.GetOutput()
    speed = vtk.vtkArrayCalculator()
    speed.SetInputConnection(r.GetOutputPort())
    speed.AddVectorArrayName("velocity")
    speed.SetFunction("mag(velocity)")
    speed.SetResultArrayName("speed")
    speed.Update()
    sphere = vtk.vtkSphereSource()
    sphere.SetRadius(1.0)  # scaled by the radius array: the glyph is the bead itself
    sphere.SetThetaResolution(12)
    sphere.SetPhiResolution(8)
    glyph = vtk.vtkGlyph3D()
    glyph.SetInputConnection(speed.GetOutputPort())
    glyph.SetSourceConnection(sphere.GetOutputPort())
    glyph.SetScaleModeToScaleByScalar()
    glyph.SetInputArrayToProcess(0, 0, 0, vtk.vtkDataObject.FIELD_ASSOCIATION_POINTS, "radius")
    glyph.SetColorModeToColorByScalar()
    glyph.SetInputArrayToProcess(3, 0, 0, vtk.vtkDataObject.FIELD_ASSOCIATION_POINTS, "speed")
    glyph.SetScaleFactor(1.0)
    glyph.Update()
    lo, hi = speed.GetOutput().GetPointData().GetArray("speed").GetRange()
    mapper = vtk.vtkPolyDataMapper()
    mapper.SetInputConnection(glyph.GetOutputPort())
    mapper.SetScalarModeToUsePointFieldData()
    mapper.SelectColorArray("speed")
    mapper.SetScalarRange(lo, hi if hi > lo else lo + 1e-12)
    lut = vtk.vtkLookupTable()
    lut.SetHueRange(0.667, 0.0)
    lut.Build()
    mapper.SetLookupTable(lut)
    actors = [vtk.vtkActor()]
    actors[0].SetMapper(mapper)
    walls_file = micro / ("walls_%s.vtp" % state)
    if walls_file.exists():
        walls = reader(walls_file)  # held: a pipeline's source must outlive the render
        w = vtk.vtkPolyDataMapper()
        w.SetInputConnection(walls.GetOutputPort())
        w.ScalarVisibilityOff()
        wa = vtk.vtkActor()
        wa.SetMapper(w)
        wa.GetProperty().SetColor(0.6, 0.6, 0.6)
        wa.GetProperty().SetOpacity(0.25)
        actors.append(wa)
    render(actors, out, bar=scalar_bar(lut, "speed (m/s)"))
    return data.GetNumberOfPoints()


def network(micro, state, out):
    import vtk
    r = reader(micro / ("contacts_%s.vtp" % state))
    mapper = vtk.vtkPolyDataMapper()
    mapper.SetInputConnection(r.GetOutputPort())
    data = r.GetOutput()
    name = "normal_force_magnitude"
    cells = data.GetCellData()
    if cells.GetArray(name) is None:
        raise SystemExit("render_states.py: %s has no cell array %s" % (r.GetFileName(), name))
    mapper.SetScalarModeToUseCellFieldData()
    mapper.SelectColorArray(name)
    lo, hi = cells.GetArray(name).GetRange()
    mapper.SetScalarRange(lo, hi)
    lut = vtk.vtkLookupTable()
    lut.SetHueRange(0.667, 0.0)
    lut.Build()
    mapper.SetLookupTable(lut)
    a = vtk.vtkActor()
    a.SetMapper(mapper)
    a.GetProperty().SetLineWidth(2)
    render([a], out, bar=scalar_bar(lut, "normal force (N)"))
    return data.GetNumberOfCells()


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("micro", help="a test's micro/ folder (states.pvd and the .vtp files)")
    ap.add_argument("--states", default="O,C,E", help="comma-separated states (default O,C,E)")
    ap.add_argument("--out", default=None, help="output folder (default: MICRO/rendered)")
    a = ap.parse_args()
    micro = pathlib.Path(a.micro)
    out = pathlib.Path(a.out) if a.out else micro / "rendered"
    rerun_under_xvfb()
    out.mkdir(parents=True, exist_ok=True)
    for s in a.states.split(","):
        n = beads(micro, s, out / ("beads_%s.png" % s))
        c = network(micro, s, out / ("network_%s.png" % s))
        print("state %s: %d beads, %d contacts -> %s, %s" % (s, n, c, out / ("beads_%s.png" % s),
                                                             out / ("network_%s.png" % s)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
