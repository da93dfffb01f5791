"""ParaView files of a run's frames, written as text: VTK XML PolyData (.vtp) and a time series
collection (.pvd), with no VTK library.

One .vtp file per frame holds one point per disk at (x, y, 0) (d_s), each a vertex cell, with
the point data ``radius`` (d_s), ``species`` (0 small, 1 large), ``velocity`` (3 components,
sqrt(g d_s), v_z = 0) and ``spin`` (omega_z, 1/t0), as ASCII. The .pvd file lists the frames
with their times (t0), so that ParaView plays them as one time series (its Glyph filter with a
sphere glyph scaled by ``radius`` draws the disks; docs/method.md).

Formats: https://docs.vtk.org/en/latest/design_documents/VTKFileFormats.html (XML PolyData,
ParaView's .pvd collection).
"""
from __future__ import annotations

import numpy as np

__all__ = ["vtp_text", "pvd_text", "POINT_DATA"]

#: point data of a frame's .vtp: name -> (VTK type, components)
POINT_DATA = {"radius": ("Float32", 1), "species": ("UInt8", 1), "velocity": ("Float32", 3),
              "spin": ("Float32", 1)}


def _values(a, integer=False):
    a = np.asarray(a).ravel()
    return " ".join(str(int(v)) for v in a) if integer else " ".join(f"{v:.7g}" for v in a)


def _array(name, vtk_type, n_comp, values, integer=False):
    return (f'        <DataArray type="{vtk_type}" Name="{name}" NumberOfComponents="{n_comp}" '
            f'format="ascii">\n          {_values(values, integer)}\n        </DataArray>\n')


def vtp_text(pos, radius, large, vel, omega):
    """The .vtp text of one frame of N disks.

    pos : (N, 2) d_s; radius : (N,) d_s; large : (N,) bool; vel : (N, 2) sqrt(g d_s);
    omega : (N,) 1/t0.
    """
    pos, vel = np.asarray(pos, float), np.asarray(vel, float)
    n = len(pos)
    for name, a, shape in (("pos", pos, (n, 2)), ("vel", vel, (n, 2)),
                           ("radius", radius, (n,)), ("large", large, (n,)),
                           ("omega", omega, (n,))):
        if np.shape(a) != shape:
            raise ValueError(f"vtp_text: {name} has shape {np.shape(a)}, expected {shape}")
    points = np.column_stack([pos, np.zeros(n)])
    vel3 = np.column_stack([vel, np.zeros(n)])
    data = {"radius": radius, "species": np.asarray(large, int), "velocity": vel3, "spin": omega}
    parts = ['<?xml version="1.0"?>\n',
             '<VTKFile type="PolyData" version="0.1" byte_order="LittleEndian">\n',
             '  <PolyData>\n',
             f'    <Piece NumberOfPoints="{n}" NumberOfVerts="{n}" NumberOfLines="0" '
             f'NumberOfStrips="0" NumberOfPolys="0">\n',
             '      <PointData Scalars="radius" Vectors="velocity">\n']
    for name, (vtk_type, n_comp) in POINT_DATA.items():
        parts.append(_array(name, vtk_type, n_comp, data[name], integer=vtk_type == "UInt8"))
    parts += ['      </PointData>\n', '      <Points>\n',
              _array("Points", "Float32", 3, points), '      </Points>\n', '      <Verts>\n',
              _array("connectivity", "Int64", 1, np.arange(n), integer=True),
              _array("offsets", "Int64", 1, np.arange(1, n + 1), integer=True),
              '      </Verts>\n', '    </Piece>\n', '  </PolyData>\n', '</VTKFile>\n']
    return "".join(parts)


def pvd_text(entries):
    """The .pvd text of a time series: ``entries`` [(t in t0, file name relative to the .pvd)]."""
    rows = "".join(f'    <DataSet timestep="{t:.9g}" group="" part="0" file="{name}"/>\n'
                   for t, name in entries)
    return ('<?xml version="1.0"?>\n'
            '<VTKFile type="Collection" version="0.1" byte_order="LittleEndian">\n'
            f'  <Collection>\n{rows}  </Collection>\n</VTKFile>\n')
