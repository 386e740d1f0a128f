"""Issue 10: an oversized mesh or an out-of-range order is refused at initialization within
seconds, with an Error-level message naming the estimate and the cap, and the instance stays
usable: after fmi2Reset valid parameters initialize and step.

Before the size check, maxh = 0.001 kept initialization busy for > 2 min at 6 GB and order = 12
for > 2 min at 13 GB. The refusal itself takes ~30 ms (the estimate); the bound of 10 s leaves
room for a loaded machine.
"""
import pytest


BAD = [(dict(maxh=0.001), ["about 7.", "dofs", "more than max_dofs = 12000"]),
       (dict(order=12), ["order must be <= 4", "got 12"]),
       (dict(max_dofs=1000), ["more than max_dofs = 1000"])]


@pytest.mark.fmu_check("fmu_size_limits.refuse_then_reset", bad_sets=[b for b, _ in BAD],
                       timeout=300)
@pytest.mark.parametrize("fidelity", ["full", "reduced", "auto"])
def test_oversized_and_absurd_sets_are_refused_fast_and_reset_recovers(fmu_check, fidelity):
    res = fmu_check
    for (bad, words), (st, elapsed, errors, refused, reset, ok, stepped, theta) in zip(
            BAD, res["out"]):
        assert st in (0, 3) and elapsed < 10.0, (bad, elapsed)
        assert errors and errors[0].startswith("initialization failed, invalid parameters:")
        for w in words:
            assert w in errors[0], (bad, errors[0])
        assert refused in (2, 3), bad            # every step refused while uninitialized
        assert reset == 0 and ok == 0 and stepped == 0, bad
        assert 0.0 < theta < 1e-3, bad           # 0.1 N m from rest for 10 ms: θ ≈ 1.1e-4 rad
