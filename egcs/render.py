"""Pictures of the building: ``ansi`` text and ``rgb_array`` images (imported lazily).

The text drawing has one row per floor, top floor first: the floor label, the waiting
passengers (``^n`` going up, ``vn`` going down), then one shaft per car. A car shows its
riders, load and state: ``[3p  240kg ^]`` moving up, ``[ 0p    0kg =]`` at rest,
``[ 2p  160kg <>]`` doors open; ``*`` marks a car at a decision point.
"""

from __future__ import annotations

import math

import numpy as np

from egcs.sim import Direction, Phase, Simulator

_ARROW = {Direction.NONE: "=", Direction.UP: "^", Direction.DOWN: "v"}
_CELL = 16


def clock_text(t: float) -> str:
    """``HH:MM:SS`` of ``t`` seconds of the day, truncated to the second."""
    t = math.floor(t)
    return f"{t // 3600:02d}:{t // 60 % 60:02d}:{t % 60:02d}"


def ansi(sim: Simulator) -> str:
    """A text picture of the shafts, cars, loads and waiting passengers."""
    rows = [
        f"t={clock_text(sim.time)}  waiting={sim.n_waiting}  riding={sim.n_riding}  "
        f"done={sim.n_finished}/{len(sim.arrival_s)}"
    ]
    positions = [sim.position(i) for i in range(len(sim.cars))]
    for floor in range(sim.floors, 0, -1):
        up = len(sim.queues[Direction.UP][floor])
        down = len(sim.queues[Direction.DOWN][floor])
        waiting = (f"^{up}" if up else "") + (f" v{down}" if down else "")
        cells = []
        for car, pos in zip(sim.cars, positions, strict=True):
            if round(pos) != floor:
                cells.append("|" + " " * (_CELL - 2) + "| ")
                continue
            state = "<>" if car.phase == Phase.DOORS else _ARROW[car.motion]
            mark = "*" if car.deciding else " "
            cells.append(f"[{len(car.riders):2d}p {car.load_kg:5.0f}kg {state:<2}]{mark}")
        rows.append(f"{floor:3d} {waiting:>8} " + "".join(cells))
    rows.append(" " * 13 + "".join(f"car_{i}".center(_CELL) + " " for i in range(len(sim.cars))))
    return "\n".join(rows)


def rgb_array(sim: Simulator, floor_px: int = 24, shaft_px: int = 32) -> np.ndarray:
    """An image (H, W, 3) uint8: shafts in grey, cars as boxes shaded by load (green when
    stopped, blue moving, orange doors open), a red bar per floor for its waiting queue."""
    floors, n = sim.floors, len(sim.cars)
    queue_px = 64
    height, width = floors * floor_px, queue_px + n * shaft_px
    img = np.full((height, width, 3), 245, dtype=np.uint8)
    for f in range(1, floors + 1):
        y = height - f * floor_px
        img[y, :] = 200
        waiting = len(sim.queues[Direction.UP][f]) + len(sim.queues[Direction.DOWN][f])
        bar = min(queue_px - 4, int(4 * math.sqrt(waiting)) * 2)
        img[y + 8 : y + floor_px - 8, 2 : 2 + bar] = (220, 40, 40)
    for i, car in enumerate(sim.cars):
        x0 = queue_px + i * shaft_px
        img[:, x0 + 2 : x0 + shaft_px - 2] = (225, 225, 225)
        y_top = int(round(height - sim.position(i) * floor_px))
        colour = {Phase.DOORS: (240, 150, 30), Phase.STOPPED: (40, 160, 70)}.get(
            car.phase, (50, 90, 200)
        )
        img[max(y_top, 0) : y_top + floor_px, x0 + 4 : x0 + shaft_px - 4] = colour
        fill = int((floor_px - 4) * min(car.load_kg / sim.capacity_kg, 1.0))
        if fill:
            img[y_top + floor_px - 2 - fill : y_top + floor_px - 2, x0 + 8 : x0 + shaft_px - 8] = 30
    return img
