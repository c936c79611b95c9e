"""A pair calibrated to a measured run (control/config/fit_run.py, ``flexarm identify CONFIG``).

The "measured" run is the ADAM pair's own configuration simulated with link 3
10 % softer and more damped than its spec (damping ratio 0.03 instead of 0.02),
with noise of 1 % of each column's variation added (seeded). The calibration
starts from the spec. Tolerances: the issue's (EI within 2 %, the damping ratio
within 10 %), far above what 1 % noise over 200 samples leaves (the standard
errors, checked to cover the truth within three).
"""

from __future__ import annotations

import numpy as np
import pytest

from flexarm.cli import main
from flexarm.control.config import load_config
from flexarm.control.config.fit_run import (
    identify_run,
    read_measured_run,
    run_columns_of,
)
from flexarm.control.config.pair import run_pair
from flexarm.exceptions import InvalidInputError
from flexarm.package_files import package_file
from flexarm.spec import load_specs

CONFIG = package_file("flexarm:examples/adam_pair.toml", "config")
TRUE = {"link3.EI": 288.1 * 0.9, "link3.damping_ratio": 0.03}
COLUMNS = ("y_a", "F_rx", "N_rz", "delta_y13", "delta_y15")
SPAN = 1.0


def _true_config():
    import dataclasses

    cfg = load_config(CONFIG)
    arms = []
    for arm in cfg.arms:
        links = [
            dataclasses.replace(s, EI_y=TRUE["link3.EI"], EI_z=TRUE["link3.EI"],
                                damping_ratio=TRUE["link3.damping_ratio"])
            if s.link == "link3" else s
            for s in arm.links
        ]  # fmt: skip
        arms.append(dataclasses.replace(arm, links=tuple(links)))
    return dataclasses.replace(cfg, arms=tuple(arms))


@pytest.fixture(scope="module")
def measured():
    out = run_pair(_true_config(), None, duration=SPAN)
    cols = run_columns_of(out.pair, out.result)
    rng = np.random.default_rng(11)
    data = {"t": cols["t"]}
    for c in COLUMNS:
        y = cols[c]
        data[c] = y + 0.01 * np.sqrt(np.mean((y - y.mean()) ** 2)) * rng.standard_normal(y.size)
    return data


def test_the_links_are_found_from_a_noisy_run(measured):
    fit = identify_run(CONFIG, measured, list(TRUE))
    by = {p.name: p for p in fit.parameters}
    assert fit.converged and all(p.fitted for p in fit.parameters)
    assert abs(by["link3.EI"].value / TRUE["link3.EI"] - 1) < 0.02
    assert abs(by["link3.damping_ratio"].value / TRUE["link3.damping_ratio"] - 1) < 0.10
    for name, p in by.items():
        assert abs(p.value - TRUE[name]) <= 3 * p.std_error
    assert np.all(fit.rms_calibrated < fit.rms_nominal) and fit.columns == COLUMNS
    assert all(s.EI_y == by["link3.EI"].value for s in fit.specs[1] if s.link == "link3")


def test_the_command_fits_a_run_and_writes_the_spec(measured, tmp_path, capsys):
    path = tmp_path / "run.csv"
    names = ["t", *COLUMNS]
    rows = np.column_stack([measured[c] for c in names])
    path.write_text(
        ",".join(names) + "\n" + "\n".join(",".join(repr(float(x)) for x in r) for r in rows) + "\n"
    )
    assert read_measured_run(path)["F_rx"].shape == measured["F_rx"].shape
    status = main([
        "identify", str(CONFIG), "--measured", str(path), "--free", "link3.EI",
        "-o", str(tmp_path / "cal.toml"),
    ])  # fmt: skip
    assert status == 0 and "runs simulated" in capsys.readouterr().out
    assert {s.link for s in load_specs(tmp_path / "cal.toml")} == {"link3", "link5"}


def test_a_run_without_columns_in_common_is_named(tmp_path):
    with pytest.raises(InvalidInputError, match="columns flexarm writes"):
        identify_run(CONFIG, {"t": np.arange(3) * 0.015, "nothing": np.zeros(3)}, "link3.EI")
    bad = tmp_path / "bad.csv"
    bad.write_text("x,y\n1,2\n")
    with pytest.raises(InvalidInputError, match="column t"):
        read_measured_run(bad)
