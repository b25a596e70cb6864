"""experiments/navigation_seeds.py's report: the cells where a method ends worse than INS alone, its
worst ratio and the MEMS 120 s ratio, from hand-made grid records (means over seeds per cell)."""

import json

from experiments.navigation_seeds import beyond_noise, report


def _row(seed_scenario, grade, L, mode, est, err, rmse=1.0, vel=0.1, nees=6.0, rejected=0, z2=None):
    return {
        "bridge_z2": z2,
        "rejected": rejected,
        "nees_end": nees,
        "scenario": seed_scenario,
        "imu_grade": grade,
        "outage_s": L,
        "nav_mode": mode,
        "estimator": est,
        "pos_error_end_m": err,
        "pos_rmse_m": rmse,
        "vel_rmse_mps": vel,
    }


def test_the_report_counts_cells_against_ins_alone_over_seeds(tmp_path):
    # two seeds; cell (straight, consumer_mems, 120): INS 10 and 30 (mean 20), bridge 4 and 8 (mean 6)
    # cell (zigzag, consumer_mems, 120): INS 10, bridge 15 in both seeds: worse, 1.5 x
    for s, ins, br in ((0, 10.0, 4.0), (1, 30.0, 8.0)):
        rows = [
            _row("straight/0", "consumer_mems", 120.0, "ins_only", "none", ins),
            _row(
                "straight/0", "consumer_mems", 120.0, "bridge", "hybrid", br, nees=30.0, rejected=1 + s, z2=2.0 + 2 * s
            ),
            _row("zigzag/0", "consumer_mems", 120.0, "ins_only", "none", 10.0),
            _row("zigzag/0", "consumer_mems", 120.0, "bridge", "hybrid", 15.0, z2=1.0),
            _row("straight/0", "consumer_mems", 0.0, "dvl_aided", "none", 0.0, rmse=2.0, vel=0.2),
            *(
                _row("straight/0", "consumer_mems", 0.0, "accel_update", e, 0.0, rmse=1.5, vel=0.1)
                for e in ("truth", "zero", "ls4", "hybrid")
            ),
        ]
        d = tmp_path / f"s{s}" / "default"
        d.mkdir(parents=True)
        (d / "results.json").write_text(json.dumps({"rows": rows, "estimators": ["out/h.pt"]}))
    text = report(tmp_path)
    assert (
        "Made by `python -m experiments.navigation_seeds run --out OUT --seeds 0 1 --variants default --estimator out/h.pt`"
        in text
    )
    # MEMS 120 s: (6 + 15) / (20 + 10) = 0.70; one cell of two worse, by 1.50
    # the largest excess over INS alone: 15 − 10 = 5 m (the zigzag cell)
    # the zigzag cell is 5 m worse in both seeds: beyond noise
    # the worst cell named, with its paired excess: +5 m in both seeds, both runs worse
    assert (
        "| bridge / hybrid | 1 of 2 | 1 | 1.50 | zigzag consumer_mems 120 s: +5.000 ± 0.000, 2 of 2 | 5.00 | 0.70 |"
        in text
    )
    assert "| bridge / estimator | consumer_mems | 120 s |" in text and "| hybrid | 1 | 1 |" in text
    # per grade and length: INS alone 20 + 10 = 30 m, the bridge (6 + 15) / 30 = 0.700
    assert "| bridge / estimator | consumer_mems, 120 s |" in text
    assert "| INS alone [m] | 30.00 |" in text and "| hybrid | 0.700 |" in text
    assert "| straight | consumer_mems | 2.000 | -25.0% | -25.0% | -25.0% | -25.0% | 0.2000 | -50.0% |" in text
    assert "## DVL outages, default" in text and "## DVL outages, no_fallback" not in text  # no runs of it
    # NEES over the 4 runs of a (mode, estimator, grade, outage) cell against the bounds of a mean of 4 χ²(6):
    # 3.10-9.84; the bridge's two cells: (30 + 6 + 30 + 6) / 4 = 18.0, outside; zero's absent
    # and the pseudo-measurements the gate refused in the row's runs: 1 + 2 for the bridge
    assert "| mode / estimator | consumer_mems, 0 s | consumer_mems, 120 s | outside the bounds | refused |" in text
    assert "| ins_only / none |  | 6.0 | 0 of 1 | 0 |" in text
    assert "| bridge / hybrid |  | 18.0* | 1 of 1 | 3 |" in text
    assert "| accel_update / hybrid | 6.0 |  | 0 of 1 | 0 |" in text
    assert "Runs per cell: 2, 4; the bounds for 4 runs: 3.10-9.84." in text
    # the bridge's σ against its errors: straight (2 + 4) / 2, zigzag 1 in both seeds
    assert "## The bridge's σ against its errors, default" in text
    assert "| bridge / estimator | straight, 120 s | zigzag, 120 s |" in text and "| hybrid | 3.00 | 1.00 |" in text


def test_worse_beyond_noise_pairs_runs_by_seed_and_scenario():
    """Paired differences of the end error (mode − INS alone, same seed and scenario): worse beyond
    noise when their mean exceeds 2 standard errors of them; a scenario's own spread cancels."""

    def rows(errs, mode="bridge"):
        return [
            {"seed": f"s{k}", "scenario": "straight/0", "pos_error_end_m": e, "nav_mode": mode}
            for k, e in enumerate(errs)
        ]

    ins = rows([10.0, 30.0, 20.0], "ins_only")
    # +1, −0.8, +0.1: mean 0.1, s.e. 0.52: noise
    assert not beyond_noise(rows([11.0, 29.2, 20.1]), ins)
    # +1.0, +1.2, +0.9 on very different scenarios: mean 1.03, s.e. 0.09: beyond it
    assert beyond_noise(rows([11.0, 31.2, 20.9]), ins)
    # pairs by seed, not by order: INS runs listed in another order give the same answer ...
    assert beyond_noise(rows([11.0, 31.2, 20.9]), list(reversed(ins)))
    # ... and INS runs of other values per seed make the same errors noise (−19, +11.2, +10.9)
    assert not beyond_noise(rows([11.0, 31.2, 20.9]), rows([30.0, 20.0, 10.0], "ins_only"))
