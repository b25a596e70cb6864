"""Stress-test outputs: results.csv/json, report.md with its tables, and the figures (heatmap, outage,
timeseries, availability). Everything is computed from the result rows of auvsim.stress.run."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from auvsim import jsonio
from auvsim.stress.grid import condition


def write_outputs(rows, preds, grid, out: Path, wall_s: float, extra_specs=()) -> str:
    out.mkdir(parents=True, exist_ok=True)
    keys = list(rows[0])
    with open(out / "results.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=keys)
        w.writeheader()
        w.writerows(rows)
    (out / "results.json").write_text(jsonio.dumps({"grid": grid, "wall_s": wall_s, "rows": rows}, indent=2))
    ests = list(dict.fromkeys(r["estimator"] for r in rows))
    scens = list(dict.fromkeys(r["scenario"] for r in rows))
    M = np.full((len(scens), len(ests)), np.nan)
    for r in rows:
        M[scens.index(r["scenario"]), ests.index(r["estimator"])] = r["rmse"]
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    # RMSE relative to a reference least squares per scenario (log2), so that estimators differ
    # visibly whatever the scenario's scale; abstained cells (no estimate at all) in grey
    ref = next((e for e in ("ls4", "ls2", "ls8") if e in ests), ests[0])
    rel = np.log2(M / M[:, [ests.index(ref)]])
    from matplotlib.colors import TwoSlopeNorm
    from matplotlib.patches import Patch

    cmap = plt.get_cmap("RdBu_r").with_extremes(bad="0.75")
    fig, ax = plt.subplots(figsize=(4 + 1.2 * len(ests), 1.5 + 0.16 * len(scens)))
    im = ax.imshow(np.ma.masked_invalid(rel), aspect="auto", cmap=cmap, norm=TwoSlopeNorm(0.0, -2.0, 2.0))
    ax.set_xticks(range(len(ests)), ests, rotation=30, ha="right")
    ax.set_yticks(range(len(scens)), scens, fontsize=7)
    cb = fig.colorbar(im, ax=ax, pad=0.02)
    cb.set_label(f"log2(RMSE / RMSE of {ref}); < 0 better than {ref}")
    ax.legend(
        handles=[Patch(color="0.75", label=f"no ratio: the estimator or {ref} abstained")],
        loc="upper left",
        bbox_to_anchor=(0.0, 1.0 + 3.0 / len(scens)),
        fontsize=8,
        frameon=False,
    )
    ax.set_title(f"RMSE by scenario relative to {ref} ({grid['label']}, body FRD)", pad=28)
    fig.savefig(out / "heatmap.png", dpi=90, bbox_inches="tight")
    plt.close(fig)
    # RMSE against outage length (nominal noise, first current)
    conds = {c: condition(grid, c) for c in dict.fromkeys(r["condition"] for r in rows)}
    length = {c: k.outage_s for c, k in conds.items() if k.is_outage}
    outs = sorted(set(length.values()))
    if outs:
        fig, ax = plt.subplots(1, 2, figsize=(10, 4))
        silent = [[], []]
        for e in ests:
            for j, key in enumerate(("rmse_in_outage", "rmse_after_outage")):
                vals = [
                    _finite_mean([r[key] for r in rows if r["estimator"] == e and length.get(r["condition"]) == L])
                    for L in outs
                ]
                if np.isfinite(vals).any():
                    ax[j].plot(outs, vals, "o-", label=e, color=f"C{ests.index(e) % 10}")  # same colour in both panels
                else:
                    silent[j].append(e)
                ax[j].set(
                    xlabel="outage length [s]",
                    ylabel=f"RMSE [m/s²] ({grid['label']}, body FRD)",
                    xscale="log",
                    title="inside the outage" if j == 0 else f"{grid['after_outage_s']:g} s after it",
                )
        for j in range(2):
            ax[j].legend(fontsize=8)
            if silent[j]:
                ax[j].text(0.02, 0.02, "no estimate: " + ", ".join(silent[j]), transform=ax[j].transAxes, fontsize=8)
        fig.tight_layout()
        fig.savefig(out / "outage.png", dpi=90)
        plt.close(fig)
        # the outage nearest 30 s, in a maneuvering scenario where there is one
        show = min(length, key=lambda c: abs(length[c] - 30.0))
        around = [s for s in scens if s.split("/")[1] == show]
        scen = next((s for s in around if not s.startswith("straight/")), around[0] if around else None)
        if scen:
            t0, span = conds[show].outage_start_s, conds[show].outage_s
            fig, ax = plt.subplots(3, 1, figsize=(10, 8), sharex=True)
            for i, axis in enumerate("xyz"):
                first = True
                for e in ests:
                    stamp, a, ok, Y, veh = preds[(scen, e)]
                    sel = (veh == 0) & (stamp > t0 - 40) & (stamp < t0 + span + 40)
                    if first:
                        ax[i].plot(stamp[sel], Y[sel, i], "k", lw=2, label="truth")
                        first = False
                    ax[i].plot(stamp[sel], np.where(ok[sel], a[sel, i], np.nan), lw=1, label=e)
                ax[i].axvspan(t0, t0 + span, color="0.85", label="outage")
                ax[i].set(ylabel=f"{grid['label']} {axis} [m/s²] (body FRD)")
            ax[0].set(title=f"{scen}, vehicle 0 (gaps: estimator abstains)")
            ax[2].set(xlabel="t [s]")
            ax[0].legend(fontsize=7, ncol=4)
            fig.tight_layout()
            fig.savefig(out / "timeseries.png", dpi=90)
            plt.close(fig)
    availability_figure(rows, out / "availability.png")
    text = table(rows)
    figs = "\n".join(
        f"![{n}]({n}.png)" for n in ("heatmap", "availability", "outage", "timeseries") if (out / f"{n}.png").exists()
    )
    (out / "report.md").write_text(
        f"# auvsim stress test\n\nGrid `{grid['name']}`, seed {grid['seed']}, label "
        f"{grid['label']}, {grid['vehicles_per_scenario']} vehicles × "
        f"{grid['duration_s']:g} s per scenario, {wall_s:.0f} s wall.\n\n"
        f"Reproduce: `python -m auvsim.stress.run --out OUT --grid GRID --seed {grid['seed']}"
        f"{''.join(f' --estimator {e}' for e in extra_specs)}` with this grid (results.json holds it).\n\n"
        f"{summary_tables(rows)}\n\n{figs}\n\nAll rows:\n\n```\n{text}\n```\n"
    )
    return text


def availability_by_condition(rows) -> tuple[list[str], list[str], np.ndarray]:
    """(conditions, estimators, A [conditions, estimators]): availability (share of DVL epochs with an
    estimate) averaged over the maneuvers, noise levels and currents of each DVL condition."""
    conds = list(dict.fromkeys(r["condition"] for r in rows))
    ests = list(dict.fromkeys(r["estimator"] for r in rows))
    A = np.array(
        [
            [
                _finite_mean([r["availability"] for r in rows if r["condition"] == c and r["estimator"] == e])
                for e in ests
            ]
            for c in conds
        ]
    )
    return conds, ests, A


def availability_figure(rows, path: Path):
    """Grouped bars: availability per DVL condition and estimator."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    conds, ests, A = availability_by_condition(rows)
    fig, ax = plt.subplots(figsize=(max(8, 0.9 * len(conds) + 2), 4))
    w = 0.8 / len(ests)
    x = np.arange(len(conds))
    for j, e in enumerate(ests):
        ax.bar(x - 0.4 + (j + 0.5) * w, A[:, j], w, label=e, color=f"C{j % 10}")
    ax.set_xticks(x, conds, rotation=30, ha="right")
    ax.set(
        ylabel="availability",
        ylim=(0, 1.05),
        title="availability (share of DVL epochs with an estimate) by DVL condition,\n"
        "mean over maneuvers, noise and current",
    )
    ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    fig.savefig(path, dpi=90, bbox_inches="tight")
    plt.close(fig)
    return fig


def summary_tables(rows) -> str:
    """Markdown: RMSE per maneuver on the nominal DVL, and per DVL condition the mean over the
    maneuvers (availability in brackets), at the noise and current the other conditions use;
    then the nominal condition at the other noise levels and currents."""
    ests = list(dict.fromkeys(r["estimator"] for r in rows))
    others = [r for r in rows if r["condition"] != "nominal"] or rows
    noise0 = max(set(r["noise_mps"] for r in others), key=[r["noise_mps"] for r in others].count)
    current0 = min(r["current_mps"] for r in rows)
    base = [r for r in rows if r["noise_mps"] == noise0 and r["current_mps"] == current0]
    cell = {(r["maneuver"], r["condition"], r["noise_mps"], r["current_mps"], r["estimator"]): r for r in rows}
    head = "| {} | " + " | ".join(ests) + " |\n| --- |" + " --- |" * len(ests)
    lines = [
        f"RMSE (m/s², body FRD) per maneuver, nominal DVL, noise {noise0:g} m/s, current {current0:g} m/s:",
        "",
        head.format("maneuver"),
    ]
    for m in dict.fromkeys(r["maneuver"] for r in base):
        vals = [cell.get((m, "nominal", noise0, current0, e)) for e in ests]
        lines.append(f"| {m} | " + " | ".join(f"{v['rmse']:.4f}" if v else "–" for v in vals) + " |")
    lines += [
        "",
        "Per DVL condition, mean over the maneuvers (availability in brackets):",
        "",
        head.format("condition"),
    ]
    for c in dict.fromkeys(r["condition"] for r in base):
        cells = []
        for e in ests:
            sel = [r for r in base if r["condition"] == c and r["estimator"] == e]
            rm, av = _finite_mean([r["rmse"] for r in sel]), _finite_mean([r["availability"] for r in sel])
            cells.append(f"{rm:.4f} ({av:.2f})" if np.isfinite(rm) else f"– ({av:.2f})")
        lines.append(f"| {c} | " + " | ".join(cells) + " |")
    for r0 in sorted({(r["noise_mps"], r["current_mps"]) for r in rows} - {(noise0, current0)}):
        sel = {
            e: _finite_mean(
                [
                    r["rmse"]
                    for r in rows
                    if r["condition"] == "nominal" and r["estimator"] == e and (r["noise_mps"], r["current_mps"]) == r0
                ]
            )
            for e in ests
        }
        lines.append(
            f"| nominal, noise {r0[0]:g} m/s, current {r0[1]:g} m/s | "
            + " | ".join(f"{v:.4f}" if np.isfinite(v) else "–" for v in sel.values())
            + " |"
        )
    crashed = sorted({(r["estimator"], r["crash_reason"]) for r in rows if r.get("crash_reason")})
    lines += [""] + [f"Crashed: {e}: {why}" for e, why in crashed] if crashed else []
    return "\n".join(lines)


def _finite_mean(values) -> float:
    v = np.asarray(values, float)
    v = v[np.isfinite(v)]
    return float(v.mean()) if len(v) else float("nan")


def table(rows) -> str:
    lines = [
        f"{'scenario':<52} {'estimator':<22} {'RMSE':>7} {'in-out':>7} {'after':>7} {'avail':>6} {'abst':>5} {'nan':>4} {'crash':>5}"
    ]
    for r in rows:
        lines.append(
            f"{r['scenario']:<52} {r['estimator'][:22]:<22} {r['rmse']:7.4f} {r['rmse_in_outage']:7.4f} "
            f"{r['rmse_after_outage']:7.4f} {r['availability']:6.2f} {r['abstentions']:5d} {r['silent_nan']:4d} {r['crashes']:5d}"
        )
    return "\n".join(lines)
