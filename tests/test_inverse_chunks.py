"""The root Jacobians of a solve done in blocks (memory: one block's temporaries, not every root's at once: a
400 000-sample solve peaked 270 MB lower) are the numbers of one block: every root's value is its own."""

from pathlib import Path

import numpy as np

import reconstruct.inverse as inv
from reconstruct.inputs.scene import load_case

ROOT = Path(__file__).resolve().parent.parent


def test_root_jacobians_in_blocks_are_the_one_block_numbers(monkeypatch):
    seen = []
    whole = inv._root_jacobian

    def record(*args, **kw):
        seen.append(args)
        return whole(*args, **kw)
    monkeypatch.setattr(inv, "_root_jacobian", record)
    inv.solve(load_case(ROOT / "cases" / "outdoor-rifle-wall-300m.toml"), samples=3000, seed=4)
    assert seen and seen[0][3].size > 500          # the solve asked for the Jacobians of many roots
    for args in seen:
        one = whole(*args, chunk=10**9)
        for chunk in (1, 97, 500):
            got = whole(*args, chunk=chunk)
            for a, b in zip(got, one, strict=True):
                np.testing.assert_array_equal(a, b)
