"""The generated family of machines (bladerub.model.generated) that tests and benchmarks use at real size."""

import numpy as np
import pytest

from bladerub.model.assembly import build_model
from bladerub.model.generated import generated_machine
from bladerub.model.system import System


def test_the_two_stage_compressor_has_its_blades_bearings_and_mistuned_blade():
    system = generated_machine()
    assert [stage.blades.count for stage in system.stages] == [24, 30]
    assert system.speed_dependent_bearings and system.cross_coupled_bearings() == (0, 1)
    lengths = [b.length for b in system.stages[1].blades.blades]
    assert sorted(set(np.round(lengths, 9))) == pytest.approx(sorted({lengths[0], lengths[2]}))
    assert lengths[2] == pytest.approx(1.005 * lengths[0]) and lengths.count(lengths[0]) == 29
    # written back and read again, the same machine (it is checked as a file is)
    assert System.from_dict(system.to_dict()) == system


@pytest.mark.parametrize("stages, blades, elements", [(1, 4, 10), (4, 50, 40)])
def test_sizes(stages, blades, elements):
    system = generated_machine(stages=stages, blades=blades, elements=elements, anisotropic=False, mistuned=False)
    model = build_model(system, 0.0)
    assert system.n_blades == stages * blades and not system.speed_dependent_bearings
    # 6 DOF a shaft node and 3 assumed modes in each of u, v, ψ a blade, less the held twist (the casings are
    # the rub's, not the rotor model's)
    assert model.n_dof == 6 * (elements + 1) + 9 * stages * blades - 1


def test_a_bad_request_says_why():
    with pytest.raises(ValueError, match="blade counts"):
        generated_machine(stages=3, blades=(10, 12))
    with pytest.raises(ValueError, match="cannot hold"):
        generated_machine(stages=4, blades=8, elements=5)
