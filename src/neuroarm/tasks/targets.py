"""Target sets: the thesis floor region (§3.2.1), the report's reach space, CSV files.

Thesis: targets lie on the floor (z = 0) in an annular sector in front of the arm (our
reconstruction: radius 0.25-0.45 m, azimuth -60..60 deg, docs/protocols.md). The training set
splits it into 50 cells of equal area (5 equal-area rings x 10 equal sectors) and draws one
uniform point in each; test sets are uniform over the whole sector.
"""

from __future__ import annotations

import csv
import dataclasses
import math
from pathlib import Path

import numpy as np

from neuroarm.errors import UserError


@dataclasses.dataclass(frozen=True)
class FloorSector:
    """Annular sector on the floor: radii in metres, azimuths in radians, height z in metres."""

    r_min: float = 0.25
    r_max: float = 0.45
    phi_min: float = -math.pi / 3
    phi_max: float = math.pi / 3
    z: float = 0.0

    def _points(self, r2: np.ndarray, phi: np.ndarray) -> np.ndarray:
        r = np.sqrt(r2)
        return np.stack([r * np.cos(phi), r * np.sin(phi), np.full_like(r, self.z)], axis=-1)

    def uniform(self, rng: np.random.Generator, n: int) -> np.ndarray:
        """``n`` points uniform in area, shape (n, 3)."""
        r2 = rng.uniform(self.r_min**2, self.r_max**2, n)
        return self._points(r2, rng.uniform(self.phi_min, self.phi_max, n))

    def stratified(self, rng: np.random.Generator, rings: int = 5, sectors: int = 10) -> np.ndarray:
        """One uniform point in each of ``rings * sectors`` cells of equal area, shape (rings*sectors, 3)."""
        r2_edges = np.linspace(self.r_min**2, self.r_max**2, rings + 1)  # equal area in r^2
        phi_edges = np.linspace(self.phi_min, self.phi_max, sectors + 1)
        i, j = np.meshgrid(np.arange(rings), np.arange(sectors), indexing="ij")
        i, j = i.ravel(), j.ravel()
        r2 = rng.uniform(r2_edges[i], r2_edges[i + 1])
        phi = rng.uniform(phi_edges[j], phi_edges[j + 1])
        return self._points(r2, phi)

    def contains(self, points: np.ndarray, tol: float = 1e-9) -> np.ndarray:
        r = np.hypot(points[:, 0], points[:, 1])
        phi = np.arctan2(points[:, 1], points[:, 0])
        return (
            (r >= self.r_min - tol) & (r <= self.r_max + tol)
            & (phi >= self.phi_min - tol) & (phi <= self.phi_max + tol)
            & (np.abs(points[:, 2] - self.z) <= 1e-6)
        )


def read_targets_csv(path: str | Path) -> np.ndarray:
    """Read targets from a CSV with header ``x,y,z`` (metres), shape (n, 3).

    Errors name the file and the row: a wrong header, a wrong column count, a non-number or a
    non-finite value.
    """
    path = Path(path)
    if not path.is_file():
        raise UserError(f"{path}: no such targets file")
    with path.open(newline="") as fh:
        rows = list(csv.reader(fh))
    if not rows:
        raise UserError(f"{path}: empty file, expected a header 'x,y,z'")
    header = [h.strip().lower() for h in rows[0]]
    if header != ["x", "y", "z"]:
        raise UserError(f"{path}: row 1: expected header 'x,y,z', got {','.join(rows[0])!r}")
    points = []
    for lineno, row in enumerate(rows[1:], start=2):
        if not row or all(not c.strip() for c in row):
            continue
        if len(row) != 3:
            raise UserError(f"{path}: row {lineno}: expected 3 columns (x,y,z), got {len(row)}")
        try:
            values = [float(c) for c in row]
        except ValueError:
            raise UserError(f"{path}: row {lineno}: not a number in {','.join(row)!r}") from None
        if not all(math.isfinite(v) for v in values):
            raise UserError(f"{path}: row {lineno}: non-finite value in {','.join(row)!r}")
        points.append(values)
    if not points:
        raise UserError(f"{path}: no target rows after the header")
    return np.asarray(points, dtype=np.float64)


def write_targets_csv(path: str | Path, points: np.ndarray) -> None:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("w", newline="") as fh:
        writer = csv.writer(fh)
        writer.writerow(["x", "y", "z"])
        for p in np.asarray(points):
            writer.writerow([f"{v:.6f}" for v in p])
