"""Write the synthetic census raster of docs/howto/real-airport.md (no real data in it).

``jaxarrival/data/examples/ams_synthetic_rd_1km.asc`` (+ ``.prj``): an ESRI ASCII grid of 1 km
cells in the Dutch national grid (RD New, EPSG:28992) round Amsterdam Schiphol, with residents
per cell made up from round "towns" (a Gaussian each, placed near real towns so that the picture
looks familiar) over a thin rural background, and nobody west of a straight-line "coast". It is
NOT census data: it exists so that the walkthrough runs anywhere without a download. The grid
stops 70 km north of runway 18R's threshold, short of the default search box, on purpose: the
walkthrough shows what the coverage warning and population.clip_box do about it.

    python scripts/make_synthetic_census.py   # rewrites the two files (deterministic)
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pyproj

OUT = Path(__file__).resolve().parent.parent / "jaxarrival" / "data" / "examples"
X0, Y0, CELL, COLS, ROWS = 70_000.0, 462_000.0, 1000.0, 80, 94  # RD metres: x 70-150 km, y 462-556 km
RURAL_PER_KM2 = 40.0
# (RD x km, RD y km, residents, radius km): made-up towns near real ones
TOWNS = [(121, 487, 870_000, 4.0), (104, 489, 160_000, 2.5), (116, 496, 150_000, 2.5),
         (104, 480, 75_000, 1.5), (111, 516, 110_000, 2.0), (126, 503, 80_000, 1.8),
         (104, 502, 80_000, 2.0), (135, 517, 70_000, 1.8), (93, 464, 125_000, 2.0),
         (114, 519, 55_000, 1.5), (113, 537, 20_000, 1.0), (140, 480, 60_000, 2.0)]


def coast_x_m(y_m):
    """The made-up coast: land east of it."""
    return 95_000.0 + 0.2 * (y_m - 480_000.0)


def grid() -> np.ndarray:
    """(ROWS, COLS) residents per cell, first row northernmost (ESRI ASCII order), whole numbers."""
    x = X0 + CELL * (np.arange(COLS) + 0.5)
    y = Y0 + CELL * (ROWS - np.arange(ROWS) - 0.5)
    xx, yy = np.meshgrid(x, y)
    land = xx > coast_x_m(yy)
    people = np.where(land, RURAL_PER_KM2 * (CELL / 1000.0) ** 2, 0.0)
    for tx, ty, n, r in TOWNS:
        d2 = ((xx - tx * 1000.0) ** 2 + (yy - ty * 1000.0) ** 2) / (r * 1000.0) ** 2
        people += land * n * (CELL / 1000.0) ** 2 / (2 * np.pi * r * r) * np.exp(-0.5 * d2)
    return np.round(people)


def main() -> None:
    values = grid()
    header = (f"ncols {COLS}\nnrows {ROWS}\nxllcorner {X0:.0f}\nyllcorner {Y0:.0f}\ncellsize {CELL:.0f}\n"
              "NODATA_value -9999\n")
    body = "\n".join(" ".join(f"{v:.0f}" for v in row) for row in values) + "\n"
    (OUT / "ams_synthetic_rd_1km.asc").write_text(header + body)
    (OUT / "ams_synthetic_rd_1km.prj").write_text(pyproj.CRS("EPSG:28992").to_wkt("WKT1_ESRI") + "\n")
    print(f"{int(values.sum())} residents in {np.count_nonzero(values)} of {values.size} cells")


if __name__ == "__main__":
    main()
