"""Writes the VTK-made fixtures under this folder (run once; outputs are committed).

Needs the `vtk` Python package (pip install vtk). The files imitate what VMTK writes:
centerlines as line cells with a `MaximumInscribedSphereRadius` point array, written by
vtkXMLPolyDataWriter in its default mode (appended, base64, zlib-compressed, UInt64
headers), plus raw-appended and ASCII variants, and a small surface mesh.

Geometry (LPS, mm): a right ICA running up +z from (-20, 0, 0) to the terminus at
(-20, 0, 60), then an M1 going lateral (-x) and an A1 going medial (+x, up). Like raw
vmtkcenterlines output, both lines start at the same inlet and share the ICA part, with
slightly different sampling.
"""
import math
import vtk

def polyline(points, radii, name_cells=None):
    pts = vtk.vtkPoints()
    pts.SetDataTypeToDouble()
    rad = vtk.vtkDoubleArray()
    rad.SetName("MaximumInscribedSphereRadius")
    lines = vtk.vtkCellArray()
    ids = vtk.vtkIntArray()
    ids.SetName("CenterlineIds")
    k = 0
    for cid, (line_pts, line_r) in enumerate(zip(points, radii)):
        lines.InsertNextCell(len(line_pts))
        for p, r in zip(line_pts, line_r):
            pts.InsertNextPoint(*p)
            rad.InsertNextValue(r)
            lines.InsertCellPoint(k)
            k += 1
        ids.InsertNextValue(cid)
    pd = vtk.vtkPolyData()
    pd.SetPoints(pts)
    pd.SetLines(lines)
    pd.GetPointData().AddArray(rad)
    pd.GetCellData().AddArray(ids)
    return pd

def ica(n, jitter):
    return [(-20.0 + jitter * math.sin(i), 0.0, 60.0 * i / (n - 1)) for i in range(n)], [2.0 - 0.4 * i / (n - 1) for i in range(n)]

def raw_centerlines():
    p0, r0 = ica(31, 0.0)
    p1, r1 = ica(41, 0.05)
    # M1: lateral (-x), from the terminus
    m1 = [(-20.0 - 25.0 * t, 0.0, 60.0 + 5.0 * t) for t in [i / 15 for i in range(1, 16)]]
    a1 = [(-20.0 + 15.0 * t, -3.0 * t, 60.0 + 12.0 * t) for t in [i / 10 for i in range(1, 11)]]
    return polyline([p0 + m1, p1 + a1], [r0 + [1.4] * len(m1), r1 + [1.1] * len(a1)])

def write(pd, name, mode):
    w = vtk.vtkXMLPolyDataWriter()
    w.SetFileName(name)
    w.SetInputData(pd)
    if mode == "ascii":
        w.SetDataModeToAscii()
        w.SetCompressorTypeToNone()
    elif mode == "raw":
        w.SetDataModeToAppended()
        w.EncodeAppendedDataOff()
    elif mode == "binary-inline":
        w.SetDataModeToBinary()
    elif mode == "uint64":
        w.SetHeaderTypeToUInt64()
    w.Write()

pd = raw_centerlines()
write(pd, "vmtk_centerlines_default.vtp", "default")
write(pd, "vmtk_centerlines_raw.vtp", "raw")
write(pd, "vmtk_centerlines_ascii.vtp", "ascii")
write(pd, "vmtk_centerlines_inline.vtp", "binary-inline")
write(pd, "vmtk_centerlines_u64.vtp", "uint64")

s = vtk.vtkSphereSource()
s.SetRadius(3.0)
s.SetThetaResolution(12)
s.SetPhiResolution(8)
s.Update()
tri = vtk.vtkTriangleFilter()
tri.SetInputConnection(s.GetOutputPort())
tri.Update()
write(tri.GetOutput(), "sphere_mesh.vtp", "default")
stl = vtk.vtkSTLWriter()
stl.SetFileName("sphere_mesh.stl")
stl.SetInputData(tri.GetOutput())
stl.SetFileTypeToBinary()
stl.Write()
