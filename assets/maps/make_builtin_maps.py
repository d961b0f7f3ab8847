"""Regenerate the built-in occupancy maps (``lshape`` and ``office``).

The maps are drawn by hand in code, deterministically (no randomness), with numpy only, and
written in the ROS ``map_server`` format: a binary PGM (``P5``, 8 bit; 254 = free,
0 = occupied) plus a YAML file. Run from anywhere::

    python assets/maps/make_builtin_maps.py            # rewrite the files beside this script
    python assets/maps/make_builtin_maps.py OUTDIR     # write them into OUTDIR instead

The test-suite regenerates both maps into a temporary folder and compares the bytes with the
committed files, so edit the drawing here and rerun the script rather than editing the PGMs.

Array convention while drawing: ``occ[ix, iy]`` with ``ix`` along x (image columns, left to
right) and ``iy`` along y (image rows, bottom to top). The PGM is written with row 0 = the
top edge (largest y), as ``map_server`` expects, and ``origin`` is the world position of the
lower-left corner of cell ``(0, 0)``.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

RESOLUTION = 0.05  # metres per cell for both built-in maps
FREE, OCCUPIED = 254, 0


def _rect(occ: np.ndarray, x0: int, y0: int, x1: int, y1: int) -> None:
    """Mark cells ``x0 <= ix < x1``, ``y0 <= iy < y1`` occupied."""
    occ[x0:x1, y0:y1] = True


def _outer_walls(occ: np.ndarray, t: int) -> None:
    occ[:t, :] = True
    occ[-t:, :] = True
    occ[:, :t] = True
    occ[:, -t:] = True


def lshape() -> np.ndarray:
    """The paper's Fig. 4 world: a 200 x 200 square room (10 m at 0.05 m) with one L obstacle.

    Returns
    -------
    numpy.ndarray
        Bool occupancy ``occ[ix, iy]`` of shape (200, 200).
    """
    occ = np.zeros((200, 200), dtype=bool)
    _outer_walls(occ, 2)
    # The L: a vertical bar 2 m wide, 6 m tall, plus a horizontal foot 5 m long, 2 m tall.
    _rect(occ, 60, 50, 100, 150)  # vertical bar   x 3.0-5.0 m, y 2.5-7.5 m
    _rect(occ, 100, 50, 150, 90)  # horizontal foot x 5.0-7.5 m, y 2.5-4.5 m
    return occ


def office() -> np.ndarray:
    """An office floor, 284 x 333 cells (14.2 m x 16.65 m at 0.05 m per cell).

    Rooms on both sides of a 2 m north-south corridor, a cross corridor, 0.9 m doors, 0.1 m
    walls, and some furniture (desks, a meeting table, pillars).

    Returns
    -------
    numpy.ndarray
        Bool occupancy ``occ[ix, iy]`` of shape (284, 333).
    """
    nx, ny = 284, 333
    occ = np.zeros((nx, ny), dtype=bool)
    _outer_walls(occ, 2)
    w = 2  # interior wall thickness (0.10 m)
    door = 18  # door width (0.90 m)

    # Main corridor: x in [122, 162) (2.0 m), running the full height.
    cx0, cx1 = 122, 162
    # Corridor walls, with doors cut later.
    _rect(occ, cx0 - w, 2, cx0, ny - 2)
    _rect(occ, cx1, 2, cx1 + w, ny - 2)
    # Cross corridor: y in [200, 236) (1.8 m), spanning the west wing to the outer wall.
    yc0, yc1 = 200, 236
    _rect(occ, 2, yc0 - w, cx0, yc0)
    _rect(occ, 2, yc1, cx0, yc1 + w)
    occ[cx0 - w:cx0, yc0:yc1] = False  # the cross corridor opens into the main corridor

    # West wing below the cross corridor: three rooms split at y = 66 and y = 132.
    for y in (66, 132):
        _rect(occ, 2, y, cx0 - w, y + w)
    # West wing above the cross corridor: two rooms split at x = 60.
    _rect(occ, 60, yc1 + w, 60 + w, ny - 2)
    # East wing: an open-plan room (y < 150), two offices (150..240, 240..330).
    _rect(occ, cx1 + w, 150, nx - 2, 150 + w)
    _rect(occ, cx1 + w, 240, nx - 2, 240 + w)

    # Doors from the main corridor (west wall, x in [cx0-w, cx0)).
    for y in (20, 90, 160):
        occ[cx0 - w:cx0, y:y + door] = False
    # Doors from the main corridor (east wall): open plan has two, the offices one each.
    for y in (30, 110, 185, 280):
        occ[cx1:cx1 + w, y:y + door] = False
    # Doors from the cross corridor into the north-west rooms.
    for x in (25, 85):
        occ[x:x + door, yc1:yc1 + w] = False
    # A door between the two south-west rooms (inner connection).
    occ[30:30 + door, 66:66 + w] = False

    # Furniture. Open-plan desks: two rows of three desks (1.0 m x 0.5 m), clear of walls.
    for dx in (0, 36):
        for dy in (0, 40, 80):
            x0, y0 = 190 + dx, 20 + dy
            _rect(occ, x0, y0, x0 + 20, y0 + 10)
    # Meeting table in the north-east office (2.0 m x 1.0 m).
    _rect(occ, 200, 270, 240, 290)
    # Two free-standing pillars (0.3 m square) in the south-west room and a cabinet
    # against the outer wall of the middle west room.
    _rect(occ, 50, 30, 56, 36)
    _rect(occ, 80, 30, 86, 36)
    _rect(occ, 2, 100, 14, 120)
    # A desk in each north-west room.
    _rect(occ, 20, 290, 44, 302)
    _rect(occ, 80, 290, 104, 302)
    return occ


def write_map_server(occ: np.ndarray, stem: str, outdir: Path, resolution: float = RESOLUTION,
                     comment: str = "") -> tuple[Path, Path]:
    """Write ``occ[ix, iy]`` as ``<stem>.pgm`` + ``<stem>.yaml`` in ``outdir``.

    Returns
    -------
    tuple of pathlib.Path
        The YAML and the PGM paths.
    """
    outdir.mkdir(parents=True, exist_ok=True)
    img = np.where(occ, OCCUPIED, FREE).astype(np.uint8).T[::-1]  # rows = y from the top
    h, w = img.shape
    pgm = outdir / f"{stem}.pgm"
    pgm.write_bytes(b"P5\n%d %d\n255\n" % (w, h) + np.ascontiguousarray(img).tobytes())
    yaml = outdir / f"{stem}.yaml"
    lines = []
    if comment:
        lines += [f"# {c}" for c in comment.splitlines()]
    lines += [
        f"image: {stem}.pgm",
        f"resolution: {resolution}",
        "origin: [0.0, 0.0, 0.0]",
        "negate: 0",
        "occupied_thresh: 0.65",
        "free_thresh: 0.196",
    ]
    yaml.write_text("\n".join(lines) + "\n")
    return yaml, pgm


def main(argv: list[str] | None = None) -> None:
    argv = sys.argv[1:] if argv is None else argv
    outdir = Path(argv[0]) if argv else Path(__file__).resolve().parent
    gen = "Generated by make_builtin_maps.py; edit that script and rerun it, not this file."
    write_map_server(lshape(), "lshape", outdir,
                     comment="Built-in map 'lshape': square room with an L-shaped obstacle "
                             "(paper Fig. 4), 200 x 200 cells.\n" + gen)
    write_map_server(office(), "office", outdir,
                     comment="Built-in map 'office': rooms, doors and corridors, "
                             "284 x 333 cells.\n" + gen)


if __name__ == "__main__":
    main()
