"""The suction cup's state: pump, pressure switch, hold, and its injected faults.

With the pump on, a lip that sits flat on one part within the adhesion gap
gets the adhesion pull; once the gap has closed (< 1 mm) the vacuum is made:
the part is held (weld, see ``vacuum_hold``) and the switch reads sealed. The
hold ends when the pump stops, the part is torn off (weld force above the
cup's pull-off force) or an injected slip fires; a torn seal does not re-form
until the pump is switched off and on again.
"""

from __future__ import annotations

from collections.abc import Callable

import mujoco
import numpy as np

from binpick.cell.sim import vacuum_hold
from binpick.cell.sim.config import SimCellConfig
from binpick.cell.sim.model_index import ModelIndex
from binpick.cell.sim.suction import read_seal

CLOSED_GAP_M = 0.001
ADHESION_GAP_M = 0.005


class SuctionCup:
    """Stateful: pump command, seal, held part, faults drawn from ``rng``."""

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData, index: ModelIndex, config: SimCellConfig,
                 rng: np.random.Generator) -> None:
        self.model, self.data, self.index, self.cfg, self.rng = model, data, index, config, rng
        self.pump_on = False
        self.held: int | None = None  # part id held by the vacuum
        self._broken = False  # injected: this activation never seals
        self._blocked = False  # a seal was lost; no new one until the pump cycles
        self._slip_at_s: float | None = None
        self.on_fault: Callable[[str], None] = lambda _kind: None  # told of each injected fault as it happens

    @property
    def sealed(self) -> bool:
        return self.held is not None

    def set_pump(self, on: bool) -> bool:
        """Switch the pump; returns True when this released a held part."""
        if on and not self.pump_on:
            rate = self.cfg.faults.suction_failure_rate
            self._broken = rate > 0 and self.rng.random() < rate
            if self._broken:
                self.on_fault("suction_failure")
        released = not on and self.pump_on and self.held is not None
        self.pump_on = bool(on)
        if not on:
            self._blocked = False
        self.update()
        return released

    def update(self) -> None:
        """One control period of the pressure switch and the hold."""
        d, idx = self.data, self.index
        if self.held is not None:
            eq = idx.part_grip_weld[self.held]
            torn = vacuum_hold.weld_force_n(self.model, d, eq) > self.cfg.suction_hold_force_n
            slipping = self._slip_at_s is not None and d.time >= self._slip_at_s
            if self.pump_on and not torn and not slipping:
                return
            if slipping and self.pump_on:
                self.on_fault("slip")
            vacuum_hold.release(d, eq)
            self.held, self._slip_at_s = None, None
            self._blocked = self.pump_on
            d.ctrl[idx.suction_actuator] = 0.0
            return
        pumping = self.pump_on and not self._broken and not self._blocked
        reading = read_seal(self.model, d, idx.tcp_site, self.cfg.tool.cup_radius_m * 0.9, ADHESION_GAP_M,
                            self.cfg.seal_max_spread_m)
        part = int(idx.body_part_id[reading.body_id]) if reading.body_id > 0 else 0
        on_part = pumping and reading.sealed and part > 0
        d.ctrl[idx.suction_actuator] = 1.0 if on_part else 0.0
        if on_part and reading.gap_m < CLOSED_GAP_M:
            vacuum_hold.engage(self.model, d, idx.part_grip_weld[part], idx.cup_body, idx.part_body[part],
                               reading.gap_m)
            d.ctrl[idx.suction_actuator] = 0.0  # the weld holds now; adhesion pulling on would fight it
            self.held = part

    def maybe_slip(self, within_s: float, in_transport: bool) -> None:
        """Fault: at the start of a transport move, the held part may slip off within it."""
        rate = self.cfg.faults.slip_rate
        if self.sealed and in_transport and rate > 0 and self.rng.random() < rate:
            self._slip_at_s = float(self.data.time + self.rng.uniform(0.1, max(0.2, within_s)))
