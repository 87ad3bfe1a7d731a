"""Seed 001's mountain as the coursework framework ships it: the ``gaussian_pyramid`` mesh.

The framework's ``prepare_shapes.py`` writes ``shapes/gaussian_pyramid.obj`` with
``generate_gaussian_pyramid4``: a 10 m square sampled every 0.5 m (20 × 20 vertices from
-5 to 4.5), each at height ``5 · exp(-(x² + y²) / (2 · 3²))`` plus one octave of Perlin
noise ``pnoise2(x / 2, y / 2)`` (the ``noise`` package), a flat copy of the grid at z = 0,
and triangles for the top, the bottom and the x-sides. Its ``gaussian_pyramid.urdf`` loads
that mesh as a fixed link of mass 1, and the mountain scripts place it at (0, 0, -1).

:func:`mountain_obj` writes the same file, character for character, from our own code:
:func:`pnoise2` is Ken Perlin's improved noise with the ``noise`` package's single-precision
arithmetic, which is what makes the vertices equal, not merely close
(``benchmarks/creature_fidelity.py`` compares them with a copy of the coursework's file).

PyBullet collides with an OBJ mesh of a URDF link as the *convex hull* of its vertices
(only ``URDF_FORCE_CONCAVE_TRIMESH`` or ``concave="yes"`` keeps the triangles), so the
framework's creatures climb the hull, a cone-like solid, not the noisy surface;
:func:`hull_heights` samples the hull's top for engines and measures that take a height
field.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

#: Ken Perlin's permutation of 0..255 (the reference "improved noise"), as the ``noise``
#: package's ``PERM`` (which repeats it twice).
_P = (
    151, 160, 137, 91, 90, 15, 131, 13, 201, 95, 96, 53, 194, 233, 7, 225, 140, 36, 103, 30,
    69, 142, 8, 99, 37, 240, 21, 10, 23, 190, 6, 148, 247, 120, 234, 75, 0, 26, 197, 62, 94,
    252, 219, 203, 117, 35, 11, 32, 57, 177, 33, 88, 237, 149, 56, 87, 174, 20, 125, 136,
    171, 168, 68, 175, 74, 165, 71, 134, 139, 48, 27, 166, 77, 146, 158, 231, 83, 111, 229,
    122, 60, 211, 133, 230, 220, 105, 92, 41, 55, 46, 245, 40, 244, 102, 143, 54, 65, 25, 63,
    161, 1, 216, 80, 73, 209, 76, 132, 187, 208, 89, 18, 169, 200, 196, 135, 130, 116, 188,
    159, 86, 164, 100, 109, 198, 173, 186, 3, 64, 52, 217, 226, 250, 124, 123, 5, 202, 38,
    147, 118, 126, 255, 82, 85, 212, 207, 206, 59, 227, 47, 16, 58, 17, 182, 189, 28, 42,
    223, 183, 170, 213, 119, 248, 152, 2, 44, 154, 163, 70, 221, 153, 101, 155, 167, 43,
    172, 9, 129, 22, 39, 253, 19, 98, 108, 110, 79, 113, 224, 232, 178, 185, 112, 104, 218,
    246, 97, 228, 251, 34, 242, 193, 238, 210, 144, 12, 191, 179, 162, 241, 81, 51, 145,
    235, 249, 14, 239, 107, 49, 192, 214, 31, 181, 199, 106, 157, 184, 84, 204, 176, 115,
    121, 50, 45, 127, 4, 150, 254, 138, 236, 205, 93, 222, 114, 67, 29, 24, 72, 243, 141,
    128, 195, 78, 66, 215, 61, 156, 180,
)
_PERM = _P + _P
#: The ``noise`` package's gradient table; 2-D noise uses the first two columns.
_GRAD = ((1, 1), (-1, 1), (1, -1), (-1, -1), (1, 0), (-1, 0), (1, 0), (-1, 0),
         (0, 1), (0, -1), (0, 1), (0, -1), (1, 0), (-1, 0), (0, -1), (0, 1))
_F = np.float32


def _lerp(t: np.float32, a: np.float32, b: np.float32) -> np.float32:
    return a + t * (b - a)


def _grad(h: int, x: np.float32, y: np.float32) -> np.float32:
    g = _GRAD[h & 15]
    return x * _F(g[0]) + y * _F(g[1])


def pnoise2(x: float, y: float, repeat: float = 1024.0, base: int = 0) -> float:
    """One octave of 2-D Perlin noise as the ``noise`` package's ``pnoise2(x, y)``
    computes it: every operation in single precision, the result widened to a double."""
    fx32, fy32, rep = _F(x), _F(y), _F(repeat)
    i = int(np.floor(np.fmod(fx32, rep)))
    j = int(np.floor(np.fmod(fy32, rep)))
    ii = int(np.fmod(_F(i + 1), rep))
    jj = int(np.fmod(_F(j + 1), rep))
    i, j, ii, jj = ((i & 255) + base, (j & 255) + base, (ii & 255) + base, (jj & 255) + base)
    x32 = fx32 - np.floor(fx32)
    y32 = fy32 - np.floor(fy32)
    six, fifteen, ten, one = _F(6), _F(15), _F(10), _F(1)
    u = x32 * x32 * x32 * (x32 * (x32 * six - fifteen) + ten)
    v = y32 * y32 * y32 * (y32 * (y32 * six - fifteen) + ten)
    a = _PERM[i]
    aa, ab = _PERM[a + j], _PERM[a + jj]
    b = _PERM[ii]
    ba, bb = _PERM[b + j], _PERM[b + jj]
    out = _lerp(v, _lerp(u, _grad(_PERM[aa], x32, y32), _grad(_PERM[ba], x32 - one, y32)),
                _lerp(u, _grad(_PERM[ab], x32, y32 - one),
                      _grad(_PERM[bb], x32 - one, y32 - one)))
    return float(out)


@dataclass(frozen=True)
class FrameworkMountain:
    """The parameters of ``generate_gaussian_pyramid4`` and where the scripts put it."""

    size: float = 10.0
    resolution: float = 0.5
    sigma: float = 3.0
    height: float = 5.0
    noise_scale: float = 0.5
    noise_factor: float = 1.0
    #: The mountain scripts load the URDF at (0, 0, -1).
    base_z: float = -1.0

    @property
    def n(self) -> int:
        return int(self.size / self.resolution)

    def vertices(self) -> list[tuple[float, float, float]]:
        """The mesh's vertices in file order: the noisy Gaussian top, then the flat base
        (whose z is the integer 0 in the file)."""
        top: list[tuple[float, float, float]] = []
        for i in range(self.n):
            for j in range(self.n):
                x = -self.size / 2 + i * self.resolution
                y = -self.size / 2 + j * self.resolution
                z = self.height * math.exp(-((x ** 2 + y ** 2) / (2 * self.sigma ** 2)))
                z += pnoise2(x * self.noise_scale, y * self.noise_scale) * self.noise_factor
                top.append((x, y, z))
        return top + [(x, y, 0) for x, y, _ in top]

    def faces(self) -> list[tuple[int, int, int]]:
        """Zero-based triangles in file order: top, bottom, then the sides."""
        n = self.n
        base = n * n
        out: list[tuple[int, int, int]] = []
        for i in range(n - 1):
            for j in range(n - 1):
                bl, br, tl, tr = i * n + j, i * n + j + 1, (i + 1) * n + j, (i + 1) * n + j + 1
                out += [(bl, br, tl), (tl, br, tr)]
        for i in range(n - 1):
            for j in range(n - 1):
                bl, br = base + i * n + j, base + i * n + j + 1
                tl, tr = base + (i + 1) * n + j, base + (i + 1) * n + j + 1
                out += [(bl, tl, br), (tl, tr, br)]
        for i in range(n - 1):
            for j in range(n):
                top, bottom = i * n + j, base + i * n + j
                top_next, bottom_next = (i + 1) * n + j, base + (i + 1) * n + j
                out += [(top, bottom, top_next), (top_next, bottom, bottom_next)]
        return out

    def obj(self) -> str:
        """The OBJ file's text, as ``prepare_shapes.py`` writes it."""
        lines = [f"v {x} {y} {z}\n" for x, y, z in self.vertices()]
        lines += [f"f {a + 1} {b + 1} {c + 1}\n" for a, b, c in self.faces()]
        return "".join(lines)

    def urdf(self, obj_name: str = "gaussian_pyramid.obj") -> str:
        """A URDF that loads the mesh as ``gaussian_pyramid.urdf`` does: one link of mass 1
        and unit inertia, the mesh as its visual and its collision, at scale 1."""
        mesh = f'<geometry><mesh filename="{obj_name}" scale="1 1 1"/></geometry>'
        origin = '<origin xyz="0 0 0" rpy="0 0 0"/>'
        return (
            '<?xml version="1.0"?>\n<robot name="mountain">\n  <link name="baseLink">\n'
            f'    <inertial>{origin}<mass value="1"/>'
            '<inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial>\n'
            f"    <visual>{origin}{mesh}</visual>\n"
            f"    <collision>{origin}{mesh}</collision>\n  </link>\n</robot>\n")

    def hull_heights(self, xs: np.ndarray, ys: np.ndarray) -> np.ndarray:
        """The top of the mesh's convex hull (placed at ``base_z``) over points (x, y);
        ``-inf`` outside its footprint."""
        from scipy.spatial import ConvexHull

        pts = np.asarray(self.vertices(), dtype=np.float64)
        hull = ConvexHull(pts)
        eq = hull.equations  # a x + b y + c z + d <= 0 inside
        up = eq[eq[:, 2] > 1e-12]
        x, y = np.asarray(xs, np.float64), np.asarray(ys, np.float64)
        # Over the footprint, the top is the lowest of the upward facets' planes.
        z = (-(up[:, 3, None] + up[:, 0, None] * x.ravel() + up[:, 1, None] * y.ravel())
             / up[:, 2, None]).min(axis=0).reshape(x.shape)
        lo = pts[:, :2].min(axis=0)
        hi = pts[:, :2].max(axis=0)
        inside = (x >= lo[0]) & (x <= hi[0]) & (y >= lo[1]) & (y <= hi[1])
        return np.where(inside, z + self.base_z, -np.inf)
