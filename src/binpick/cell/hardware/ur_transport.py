"""The part of ``ur_rtde``'s API that the UR robot driver uses, as one transport: the real one
(:class:`RtdeTransport`, the optional extra ``binpick[ur]``) or a dry run that records what would be sent
(:mod:`binpick.cell.hardware.ur_dry_run`).

Poses are ``ur_rtde``'s: ``[x, y, z, rx, ry, rz]`` of the TCP in the robot's base frame, metres, with the
rotation as an axis-angle vector in radians. Joint positions are radians. Digital inputs are numbered as
``getDigitalInState`` numbers them: 0–7 standard, 8–15 configurable, 16–17 the tool's.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from typing import Protocol, runtime_checkable

from binpick.cell.hardware.optional_import import import_extra

__all__ = ["URTransport", "RtdeTransport", "OUTPUT_BANKS"]

OUTPUT_BANKS = ("tool", "standard", "configurable")


@runtime_checkable
class URTransport(Protocol):
    """What the UR driver sends and reads (``ur_rtde`` method names), plus the clock it waits on."""

    def moveL(self, pose: Sequence[float], speed: float, acceleration: float, asynchronous: bool = False) -> bool: ...
    def moveJ(self, q: Sequence[float], speed: float, acceleration: float, asynchronous: bool = False) -> bool: ...
    def stopL(self, a: float) -> None: ...
    def getAsyncOperationProgress(self) -> int:
        """≥ 0 while an asynchronous move runs, < 0 when none does."""
        ...
    def isPoseWithinSafetyLimits(self, pose: Sequence[float]) -> bool: ...
    def getInverseKinematicsHasSolution(self, pose: Sequence[float]) -> bool: ...
    def getForwardKinematics(self, q: Sequence[float]) -> list[float]: ...
    def getActualTCPPose(self) -> list[float]: ...
    def getDigitalInState(self, input_id: int) -> bool: ...
    def isProtectiveStopped(self) -> bool: ...
    def unlockProtectiveStop(self) -> bool:
        """Clear a protective stop (the dashboard server's ``unlock protective stop``)."""
        ...
    def setDigitalOut(self, bank: str, output_id: int, level: bool) -> bool:
        """``setToolDigitalOut`` / ``setStandardDigitalOut`` / ``setConfigurableDigitalOut``."""
        ...
    def now_s(self) -> float: ...
    def sleep(self, seconds: float) -> None: ...
    def close(self) -> None: ...


class RtdeTransport:
    """The real robot through ``ur_rtde`` (control, receive and IO interfaces, and the dashboard client for
    protective stops). Untested here: it needs a robot or URSim at ``host``.

    Args:
        host: the controller's address.
    """

    def __init__(self, host: str) -> None:
        rtde_control = import_extra("rtde_control", "ur", "the UR robot driver")
        rtde_receive = import_extra("rtde_receive", "ur", "the UR robot driver")
        rtde_io = import_extra("rtde_io", "ur", "the UR robot driver")
        dashboard = import_extra("dashboard_client", "ur", "the UR robot driver")
        self._c = rtde_control.RTDEControlInterface(host)
        self._r = rtde_receive.RTDEReceiveInterface(host)
        self._io = rtde_io.RTDEIOInterface(host)
        self._dash = dashboard.DashboardClient(host)
        self._dash.connect()

    def moveL(self, pose, speed, acceleration, asynchronous=False):
        return bool(self._c.moveL(list(pose), speed, acceleration, asynchronous))

    def moveJ(self, q, speed, acceleration, asynchronous=False):
        return bool(self._c.moveJ(list(q), speed, acceleration, asynchronous))

    def stopL(self, a):
        self._c.stopL(a)

    def getAsyncOperationProgress(self):
        return int(self._c.getAsyncOperationProgress())

    def isPoseWithinSafetyLimits(self, pose):
        return bool(self._c.isPoseWithinSafetyLimits(list(pose)))

    def getInverseKinematicsHasSolution(self, pose):
        return bool(self._c.getInverseKinematicsHasSolution(list(pose)))

    def getForwardKinematics(self, q):
        return list(self._c.getForwardKinematics(list(q)))

    def getActualTCPPose(self):
        return list(self._r.getActualTCPPose())

    def getDigitalInState(self, input_id):
        return bool(self._r.getDigitalInState(int(input_id)))

    def isProtectiveStopped(self):
        return bool(self._r.isProtectiveStopped())

    def unlockProtectiveStop(self):
        self._dash.unlockProtectiveStop()
        return not self.isProtectiveStopped()

    def setDigitalOut(self, bank, output_id, level):
        call = {"tool": self._io.setToolDigitalOut, "standard": self._io.setStandardDigitalOut,
                "configurable": self._io.setConfigurableDigitalOut}[bank]
        return bool(call(int(output_id), bool(level)))

    def now_s(self):
        return time.monotonic()

    def sleep(self, seconds):
        time.sleep(max(0.0, float(seconds)))

    def close(self):
        for part in (self._c.stopScript, self._c.disconnect, self._r.disconnect, self._io.disconnect,
                     self._dash.disconnect):
            try:
                part()
            except Exception:  # noqa: BLE001 — closing what is left
                pass
