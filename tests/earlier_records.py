"""Travels of records refined before a rule changed them, for tests of that rule to start from."""

from __future__ import annotations

#: Cap 1's travels (deg, per digit: flexion, v3, v4) as refined before the refiner held undetermined
#: axes that carry its turn: their ring v3 travel, a direction the robust gist did not give,
#: carried it (+93.3 deg; held, +5.1). Tests of that rule start from them.
CAP1_BEFORE_AXIS_RULE: dict[str, tuple[float, float, float]] = {
    "thumb": (18.0, 51.5, 33.0),
    "first": (36.0, 0.0, 19.0),
    "middle": (12.5, 34.5, 44.0),
    "ring": (14.5, 60.5, 45.0),
    "little": (20.0, 20.0, 20.0),
}
