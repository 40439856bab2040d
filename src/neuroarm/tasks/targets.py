"""Target sets: the thesis floor region (§3.2.1), the report's reach space, CSV files.

Thesis: targets lie on the floor (z = 0) in an annular sector in front of the arm (our
reconstruction: radius 0.25-0.45 m, azimuth -60..60 deg, docs/protocols.md). The training set
splits it into 50 cells of equal area (5 equal-area rings x 10 equal sectors) and draws one
uniform point in each; test sets are uniform over the whole sector.
"""

from __future__ import annotations

import csv
import dataclasses
import io
import math
from pathlib import Path

import numpy as np

from neuroarm.atomic import atomic_write_text
from neuroarm.errors import UserError
from neuroarm.readers import read_text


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


TARGET_COLUMNS = ["x", "y", "z"]
SCENARIO_COLUMNS = ["x", "y", "z", "ox", "oy", "oz", "radius"]  # target, then one sphere obstacle


def read_scenarios_csv(path: str | Path) -> tuple[np.ndarray, np.ndarray | None]:
    """Read targets, and obstacles where the file has them, from a CSV (metres).

    Header ``x,y,z`` (targets only) or ``x,y,z,ox,oy,oz,radius`` (one sphere per target).
    Returns ``(targets (n, 3), obstacles (n, 1, 4) or None)``. Errors name the file and the row:
    a wrong header, a wrong column count, a non-number, a non-finite value, a radius <= 0.
    """
    path = Path(path)
    try:
        rows = list(csv.reader(io.StringIO(read_text(path, "targets"), newline="")))
    except csv.Error as exc:
        raise UserError(f"{path}: not a CSV file: {exc}") from None
    if not rows:
        raise UserError(f"{path}: empty file, expected a header 'x,y,z'")
    header = [h.strip().lower() for h in rows[0]]
    if header not in (TARGET_COLUMNS, SCENARIO_COLUMNS):
        raise UserError(f"{path}: row 1: expected header 'x,y,z' or '{','.join(SCENARIO_COLUMNS)}', "
                        f"got {','.join(rows[0])!r}")
    n_col = len(header)
    values_all = []
    for lineno, row in enumerate(rows[1:], start=2):
        if not row or all(not c.strip() for c in row):
            continue
        if len(row) != n_col:
            raise UserError(f"{path}: row {lineno}: expected {n_col} columns ({','.join(header)}), got {len(row)}")
        try:
            values = [float(c) for c in row]
        except ValueError:
            raise UserError(f"{path}: row {lineno}: not a number in {','.join(row)!r}") from None
        if not all(math.isfinite(v) for v in values):
            raise UserError(f"{path}: row {lineno}: non-finite value in {','.join(row)!r}")
        if n_col == 7 and values[6] <= 0:
            raise UserError(f"{path}: row {lineno}: obstacle radius must be > 0, got {values[6]}")
        values_all.append(values)
    if not values_all:
        raise UserError(f"{path}: no target rows after the header")
    data = np.asarray(values_all, dtype=np.float64)
    return data[:, :3], (data[:, None, 3:] if n_col == 7 else None)


def read_targets_csv(path: str | Path) -> np.ndarray:
    """Targets (n, 3) m from a CSV with header ``x,y,z`` (or a scenario file: its targets)."""
    return read_scenarios_csv(path)[0]


def write_targets_csv(path: str | Path, points: np.ndarray) -> None:
    """Targets (n, 3) m as ``x,y,z``, written whole or not at all."""
    fh = io.StringIO(newline="")
    writer = csv.writer(fh)
    writer.writerow(["x", "y", "z"])
    for p in np.asarray(points):
        writer.writerow([f"{v:.6f}" for v in p])
    atomic_write_text(Path(path), fh.getvalue())


def write_scenarios_csv(path: str | Path, targets: np.ndarray, obstacles: np.ndarray) -> None:
    """Targets (n, 3) and one sphere per target (n, 1, 4) as ``x,y,z,ox,oy,oz,radius``."""
    fh = io.StringIO(newline="")
    writer = csv.writer(fh)
    writer.writerow(SCENARIO_COLUMNS)
    for t, o in zip(np.asarray(targets), np.asarray(obstacles)[:, 0]):
        writer.writerow([f"{v:.6f}" for v in (*t, *o)])
    atomic_write_text(Path(path), fh.getvalue())
