"""The rows' certificate (flexarm.row_certificate) against the tests it stands for.

A certified answer must be the one :meth:`DirectStep.kept_rows`'s tests give and
:func:`reduce_rows` gives, up to the certificate's radius, in the directions that move
the answer most: the kept rows' smallest singular value down (Weyl's inequality is
tight there) and a dropped row's norm up. The radius itself is checked just inside and
just outside.
"""

from __future__ import annotations

import numpy as np
import pytest

from flexarm import kernel as fk
from flexarm.kkt import reduce_rows
from flexarm.python_step import DirectStep, Kept
from flexarm.row_certificate import RowCertificate


def _answer(kept):
    """A kept-rows answer as comparable values (``None``: dependent)."""
    if kept is None:
        return None
    return np.arange(6)[kept.rows].tolist(), kept.A.tolist(), kept.S_c.tolist(), kept.S_f.tolist()


def _certificate_cases(rng, n):
    """Rows with every one kept, with zero rows, and with a tiny row (dropped)."""
    full = rng.standard_normal((6, n))
    return {
        "every row": full,
        "zero rows": full * np.array([1, 1, 1, 0, 0, 1])[:, None],
        "tiny row": full * np.array([1, 1e-9, 1, 1, 1, 1])[:, None],
    }


@pytest.mark.parametrize("seed", range(4))
def test_a_certified_answer_is_the_tests_answer_to_the_edge(adam, seed):
    """Where the last tests' answer is certified (RowCertificate), kept_rows gives it
    without the tests: at the radius's edge in the directions that move the answer most
    (the kept rows' smallest singular value down, a dropped row's norm up), the tests
    and reduce_rows give the same answer; just outside the radius, the tests run."""
    rng = np.random.default_rng(seed)
    for label, A0 in _certificate_cases(rng, adam.nv).items():
        step = DirectStep(adam, 1e-3, 0.2, np.zeros(adam.nv), None)
        step.kept_rows(A0)
        sure = step._sure
        assert sure is not None, label
        kept = np.zeros(6, bool)
        kept[sure.rows] = True
        if sure.weight is None:
            rho, rho_z = np.sqrt(sure.limit), None
        else:
            w = sure.weight.reshape(6, -1)[:, 0]
            rho, rho_z = 1.0 / w[kept][0], 1.0 / w[~kept][0]
        U, _, Vt = np.linalg.svd(A0[kept])
        edges = {"smallest singular value": np.zeros_like(A0)}
        edges["smallest singular value"][kept] = -np.outer(U[:, -1], Vt[-1])
        for i in np.flatnonzero(~kept):
            up = np.zeros_like(A0)
            row = A0[i] if np.any(A0[i]) else rng.standard_normal(adam.nv)
            up[i] = row / np.linalg.norm(row) * (rho_z / rho)  # f rho_z along the row
            edges[f"dropped row {i}"] = up
        for edge, direction in edges.items():
            for f, covered in ((0.999, True), (1.001, False)):
                A = A0 + f * rho * direction
                assert sure.covers(A) is covered, (label, edge, f)
                truth = _answer(DirectStep(adam, 1e-3, 0.2, np.zeros(adam.nv), None).kept_rows(A))
                step._sure = sure
                assert _answer(step.kept_rows(A)) == truth, (label, edge, f)
                if covered:
                    red = reduce_rows(A, np.zeros(6), 1e-7)
                    assert red.basis is None and red.rank == kept.sum(), (label, edge)
                    if red.rows is not None:
                        np.testing.assert_array_equal(red.rows, kept)


@pytest.mark.parametrize("decade", range(-9, 1))
def test_a_near_dependent_answer_is_certified_only_where_safe(adam, decade):
    """Rows whose smallest singular value spans the tests' tolerance (1e-7 of the row
    scale): a certificate is given only where, at its edge, reduce_rows still keeps
    every row; NaN is never covered."""
    rng = np.random.default_rng(decade + 20)
    U, _, Vt = np.linalg.svd(rng.standard_normal((6, adam.nv)), full_matrices=False)
    s = np.array([3.0, 2.0, 1.5, 1.0, 0.7, 10.0**decade])
    A0 = (U * s) @ Vt
    step = DirectStep(adam, 1e-3, 0.2, np.zeros(adam.nv), None)
    tested = step.kept_rows(A0)
    sure = step._sure
    if sure is None:
        return
    assert decade > -7  # within the tolerance's reach no certificate is given
    assert np.arange(6)[tested.rows].tolist() == list(range(6))
    A = A0 - 0.999 * np.sqrt(sure.limit) * np.outer(U[:, -1], Vt[-1])
    assert sure.covers(A)
    red = reduce_rows(A, np.zeros(6), 1e-7)
    assert red.basis is None and red.rows is None and red.rank == 6
    assert not sure.covers(np.full_like(A0, np.nan))


def test_a_certificate_that_does_not_last_backs_off(adam, monkeypatch):
    """Rows that jump every step: after a certificate that answered no step, the next 64
    tested steps make none (each would cost an SVD), and every answer is the tests'."""
    made = []
    of = RowCertificate.of.__func__
    monkeypatch.setattr(
        RowCertificate, "of", classmethod(lambda cls, *a: made.append(1) or of(cls, *a))
    )
    rng = np.random.default_rng(7)
    step = DirectStep(adam, 1e-3, 0.2, np.zeros(adam.nv), None)
    fresh = DirectStep(adam, 1e-3, 0.2, np.zeros(adam.nv), None)
    for _ in range(100):
        A = rng.standard_normal((6, adam.nv))
        tested = fresh._tested(A)  # the tests alone
        assert _answer(step.kept_rows(A)) == _answer(tested and Kept(*tested))
    assert len(made) == 3  # steps 1 and 2, then step 67 after 64 without


# The kernel's RowReduction (kernel/src/kkt.cpp) carries the same certificate.


def _kernel_answers(As, certificate):
    """(mode, rows, rank, certified) of the kernel's RowReduction over ``As`` in turn."""
    return fk._ext.row_reductions([np.asarray(A, float) for A in As], 1e-7, certificate)


@pytest.mark.parametrize("seed", range(3))
def test_the_kernels_certified_answer_is_its_tests_answer_to_the_edge(adam, seed):
    """The kernel's certificate: inside the radius (the Python certificate's, the same
    bound) the reduction is answered without the tests and equals theirs; just outside,
    in the direction that moves the answer most, the tests run."""
    rng = np.random.default_rng(seed + 10)
    for label, A0 in _certificate_cases(rng, adam.nv).items():
        step = DirectStep(adam, 1e-3, 0.2, np.zeros(adam.nv), None)
        step.kept_rows(A0)
        sure = step._sure
        assert isinstance(sure, RowCertificate)
        kept = np.zeros(6, bool)
        kept[sure.rows] = True
        rho = (
            np.sqrt(sure.limit)
            if sure.weight is None
            else 1.0 / sure.weight[~np.repeat(~kept, adam.nv)][0]
        )
        U, _, Vt = np.linalg.svd(A0[kept])
        down = np.zeros_like(A0)
        down[kept] = -np.outer(U[:, -1], Vt[-1])
        for f, covered in ((0.999, True), (1.001, False)):
            seq = [A0, A0 + f * rho * down]
            got = _kernel_answers(seq, True)
            plain = _kernel_answers(seq, False)
            assert [g[:3] for g in got] == [p[:3] for p in plain], (label, f)
            assert got[1][3] is covered, (label, f)
            assert not any(p[3] for p in plain)
            assert got[1][1] == np.flatnonzero(kept).tolist(), label
        assert not _kernel_answers([A0, np.full_like(A0, np.nan)], True)[1][3]


def test_the_kernels_certificate_backs_off_and_keeps_every_answer(adam):
    """Rows that jump every step, then rows that move slowly: every answer is the tests'
    own. The jumps' certificates answer nothing, so after the second one the next 64
    tested steps make none (steps 3-66), nor after the third (67, then 68-131); the
    certificate made at step 132 answers the slow rows from then on."""
    rng = np.random.default_rng(8)
    A0, N = rng.standard_normal((6, adam.nv)), rng.standard_normal((6, adam.nv))
    jumps = [rng.standard_normal((6, adam.nv)) for _ in range(70)]
    slow = [A0 + 1e-5 * k * N for k in range(100)]
    got = _kernel_answers(jumps + slow, True)
    plain = _kernel_answers(jumps + slow, False)
    assert [g[:3] for g in got] == [p[:3] for p in plain]
    assert [i + 1 for i, g in enumerate(got) if g[3]] == list(range(133, 171))


@pytest.mark.parametrize("decade", range(-9, 1))
def test_the_kernel_certifies_near_dependent_rows_where_python_does(adam, decade):
    """The same near-dependent rows as above: the kernel's reduction answers the same rows
    again from its certificate exactly where the Python certificate exists (the same
    bound), and its answers are those of its tests."""
    rng = np.random.default_rng(decade + 20)
    U, _, Vt = np.linalg.svd(rng.standard_normal((6, adam.nv)), full_matrices=False)
    A0 = (U * np.array([3.0, 2.0, 1.5, 1.0, 0.7, 10.0**decade])) @ Vt
    step = DirectStep(adam, 1e-3, 0.2, np.zeros(adam.nv), None)
    step.kept_rows(A0)
    got = _kernel_answers([A0, A0], True)
    assert [g[:3] for g in got] == [p[:3] for p in _kernel_answers([A0, A0], False)]
    assert got[1][3] is (step._sure is not None)
