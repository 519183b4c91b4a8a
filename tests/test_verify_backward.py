"""verify's dddq_vs_pinocchio row compares ∂q̈/∂x through M (a backward error): it must
still fail for a derivative that is wrong by more than rounding."""

from __future__ import annotations

import numpy as np
import pytest

from armdyn.derive.reference import PinocchioReference
from armdyn.derive.verify import run_checks
from helpers import ARM3_GENERATED


@pytest.mark.parametrize("block", [0, 1, 2])
def test_dddq_row_fails_for_a_wrong_reference(monkeypatch, block):
    """Pinocchio's ∂q̈/∂q, ∂q̈/∂q̇ or M⁻¹ perturbed by 1e-6 of its scale: the row fails."""
    original = PinocchioReference.aba_derivatives

    def perturbed(self, *args):
        out = [np.array(x, dtype=float) for x in original(self, *args)]
        out[block][0, 0] += 1e-6 * max(1.0, np.abs(out[block]).max())
        return tuple(out)

    assert run_checks(ARM3_GENERATED, n_states=3).check("dddq_vs_pinocchio").passed
    monkeypatch.setattr(PinocchioReference, "aba_derivatives", perturbed)
    row = run_checks(ARM3_GENERATED, n_states=3).check("dddq_vs_pinocchio")
    assert not row.passed and row.error > 1e-8
