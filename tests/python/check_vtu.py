"""Reads kcview's ParaView export with meshio, a reader kcview does not share code with, and
checks it against what is known without kcview's solver.

    python check_vtu.py drift DIR/drifting-block.pvd VX VY VZ LX LY LZ
        A freely drifting block: every frame's points are X + v t for the time the .pvd gives,
        `displacement` is v t, `volume_ratio` is 1, and the hexahedra fill the block's volume
        LX LY LZ with positive volumes (VTK's node order).
    python check_vtu.py fracture DIR/NAME.pvd
        A run with fracture: only hexahedra and vertex cells, every point in a cell, a vertex
        cell exactly at the points no hexahedron holds, fewer hexahedra as elements die, every
        field finite.

Exits 1 with the first failure's reason; prints one line per series checked.
"""

import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import meshio
import numpy as np


def fail(message):
    print(f"check_vtu: {message}", file=sys.stderr)
    sys.exit(1)


def series(pvd):
    root = ET.parse(pvd).getroot()
    if root.get("type") != "Collection":
        fail(f"{pvd}: not a VTK collection")
    sets = [(float(d.get("timestep")), pvd.parent / d.get("file")) for d in root.iter("DataSet")]
    if not sets:
        fail(f"{pvd}: no data sets")
    times = [t for t, _ in sets]
    if any(b <= a for a, b in zip(times, times[1:])):
        fail(f"{pvd}: times not increasing: {times}")
    return [(t, meshio.read(f)) for t, f in sets]


def hex_volumes(points, hexes):
    """Volumes of hexahedra in VTK's node order, as the sum of six tetrahedra around the
    diagonal 0–6 (exact for any hexahedron with planar faces)."""
    p = points[hexes]
    tets = [(1, 2, 6), (2, 3, 6), (3, 7, 6), (7, 4, 6), (4, 5, 6), (5, 1, 6)]
    v = np.zeros(len(hexes))
    for a, b, c in tets:
        d0 = p[:, a] - p[:, 0]
        d1 = p[:, b] - p[:, 0]
        d2 = p[:, c] - p[:, 0]
        v += np.einsum("ij,ij->i", d0, np.cross(d1, d2)) / 6.0
    return v


def cells_of(mesh, kind):
    """The point indices of the cells of one kind. meshio 5.3.5 hands UInt64 connectivity
    (vtkio's, valid VTK) back as float64, exact below 2^53: cast back, checking that."""
    blocks = [b.data for b in mesh.cells if b.type == kind]
    if not blocks:
        return np.zeros((0, 1), np.int64)
    data = np.concatenate(blocks)
    indices = data.astype(np.int64)
    if not (indices == data).all():
        fail(f"{kind} connectivity is not integral")
    return indices


def check_drift(pvd, velocity, size):
    frames = series(pvd)
    reference = None
    for t, mesh in frames:
        points = mesh.points.astype(np.float64)
        displacement = mesh.point_data["displacement"].astype(np.float64)
        scale = np.abs(points).max()
        # The export is f32: x and X are each rounded to half a unit in the last place, so
        # x − X is exact to about 2 ε₃₂ |x|.
        rounding = 2 * np.finfo(np.float32).eps * scale
        expected = velocity * t
        if not np.allclose(displacement, expected, rtol=0, atol=rounding):
            fail(f"{pvd} at t = {t:e} s: displacement {displacement[0]} is not v t = {expected}")
        x0 = points - displacement
        if reference is None:
            reference = x0
        elif not np.allclose(x0, reference, rtol=0, atol=rounding):
            fail(f"{pvd} at t = {t:e} s: points less displacement moved (largest {np.abs(x0 - reference).max():e} m)")
        if not np.allclose(mesh.point_data["volume_ratio"], 1.0, rtol=0, atol=1e-6):
            fail(f"{pvd} at t = {t:e} s: volume_ratio is not 1")
        hexes = cells_of(mesh, "hexahedron")
        volumes = hex_volumes(points, hexes)
        if (volumes <= 0).any():
            fail(f"{pvd} at t = {t:e} s: {int((volumes <= 0).sum())} hexahedra of non-positive volume (node order)")
        total = np.prod(size)
        if abs(volumes.sum() - total) > 1e-5 * total:
            fail(f"{pvd} at t = {t:e} s: the hexahedra hold {volumes.sum():e} m³, the block {total:e} m³")
    print(f"check_vtu: {pvd.name}: {len(frames)} frames drift as X + v t and fill {np.prod(size):.3e} m³")


def check_fracture(pvd):
    frames = series(pvd)
    counts = []
    for t, mesh in frames:
        kinds = {b.type for b in mesh.cells}
        if not kinds <= {"hexahedron", "vertex"}:
            fail(f"{pvd} at t = {t:e} s: unexpected cells {kinds}")
        n = len(mesh.points)
        hexes = cells_of(mesh, "hexahedron")
        vertices = cells_of(mesh, "vertex").ravel()
        held = np.zeros(n, bool)
        held[hexes.ravel()] = True
        alone = np.zeros(n, bool)
        alone[vertices] = True
        if len(vertices) != len(set(vertices.tolist())):
            fail(f"{pvd} at t = {t:e} s: a point has two vertex cells")
        if (held == alone).any():
            i = int(np.flatnonzero(held == alone)[0])
            fail(f"{pvd} at t = {t:e} s: point {i} is {'in both a hexahedron and a vertex cell' if held[i] else 'in no cell'}")
        for name, values in mesh.point_data.items():
            if len(values) != n or not np.isfinite(values).all():
                fail(f"{pvd} at t = {t:e} s: field {name} is not finite at every point")
        counts.append(len(hexes))
    if any(b > a for a, b in zip(counts, counts[1:])):
        fail(f"{pvd}: the number of hexahedra grows: {counts}")
    if counts[-1] == counts[0]:
        fail(f"{pvd}: no element died ({counts[0]} hexahedra throughout): the check saw no fracture")
    print(f"check_vtu: {pvd.name}: {len(frames)} frames, hexahedra {counts[0]} → {counts[-1]}, every point in one kind of cell")


def main(argv):
    if len(argv) >= 2 and argv[0] == "drift" and len(argv) == 8:
        numbers = np.array([float(a) for a in argv[2:]])
        check_drift(Path(argv[1]), numbers[:3], numbers[3:])
    elif len(argv) == 2 and argv[0] == "fracture":
        check_fracture(Path(argv[1]))
    else:
        fail(__doc__)


if __name__ == "__main__":
    main(sys.argv[1:])
