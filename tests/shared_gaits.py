"""Gaits several test modules teach (a helper module, not a test module: pytest puts
``tests/`` on the path, so ``from shared_gaits import TEST_WALK``)."""

from __future__ import annotations

from tigrillo_lib import cpg

#: A walk-like CPG: hips 40° front and hind, duty 0.7 / 0.6, FR 175°, HL 265°, HR 95° ahead
#: of FL; the learning tests' ``TEST_GAITS = {"testgait": TEST_WALK}`` (the gait_dir fixture)
TEST_WALK = cpg.CPGParams(amplitude_front_deg=40.0, amplitude_hind_deg=40.0, duty_front=0.7,
                          duty_hind=0.6, offset_front_deg=10.0, offset_hind_deg=0.0,
                          po_fr_deg=175.0, po_hl_deg=265.0, po_hr_deg=95.0)
