"""DIR/report.md of an experiment, with its figures: the published Tables 2-4 beside ours.

Everything comes from summary.json's content and the session files of the participants'
folders; the published values are the context's (:mod:`mmm_toolkit.experiment.published`).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import pandas as pd

from mmm_toolkit.experiment import figures
from mmm_toolkit.experiment.design import MBC, RULE
from mmm_toolkit.experiment.published import PublishedResults, published_results
from mmm_toolkit.experiment.summary import COST
from mmm_toolkit.markdown import number, table
from mmm_toolkit.output import write_text_atomically

REPORT_FILE, FIGURES_FOLDER = "report.md", "figures"
TRAJECTORY_PARTICIPANTS = 2


def write_report(summary: Mapping[str, Any], directory: Path) -> Path:
    """report.md and its PNGs (DIR/figures/) of the experiment whose summary is given."""
    folder = directory / FIGURES_FOLDER
    folder.mkdir(parents=True, exist_ok=True)
    published = published_results(summary["context"])
    lines = [
        *_header(summary),
        *_table4(summary, published, folder),
        *_oracles(summary, folder),
        *_identification(summary, published),
        *_stability(summary),
        *_trajectories(summary, directory, folder),
        *_participants(summary),
    ]
    return write_text_atomically(directory / REPORT_FILE, "\n".join(lines) + "\n")


def _pct(value: float | None) -> str:
    return number(value, 3)


def _share(value: float | None) -> str:
    return number(None if value is None else 100 * value, 3)


def _p(value: float | None) -> str:
    return "-" if value is None else format(value, ".3g")


def _image(folder: Path, path: Path, text: str) -> str:
    return f"![{text}]({folder.name}/{path.name})"


def _header(summary: Mapping[str, Any]) -> list[str]:
    design = summary["design"]
    n = len(summary["participants"])
    variants = ", ".join(summary["variants"]) or "none"
    return [
        f"# In-silico experiment: {summary['model']} ({variants}), {n} participants",
        "",
        f"Cohort seed {summary['seed']}; {summary['tool']}; {summary['seconds']:.0f} s. "
        "Per simulated participant: a ground truth drawn (`mmm simulate-cohort`'s draw, "
        f"parameters {_draw(summary['parameter_draw'])}), its "
        "two training sessions played, the model fitted to them (Approach B with automatic "
        f"simplification, {_starts(design['starts'])}), the stability "
        "check of the fitted model, then session 3 played from the same ground truth once "
        "per arm: the model-based controller with the fitted model (`mbc`, horizon "
        f"{design['horizon']}) and the rule-based robot (`rule`); the oracles use the true "
        "model (`true_mbc`) or the best fixed candidate in hindsight (`best_fixed`). The "
        "measurements are the simulated person's true states. Every arm meets the same "
        "person in the same state with the same random streams, so the order of the arms "
        "(counterbalanced as in the study, recorded per participant) cannot matter here.",
        "",
    ]


def _draw(draw: str) -> str:
    return "from the model's priors" if draw == "prior" else "uniform within their bounds"


def _starts(starts: int | None) -> str:
    return "the model file's starts" if starts is None else f"{starts} starts per stage"


def _label(variable: str) -> str:
    return "J (true cost)" if variable == COST else variable


def _table4(
    summary: Mapping[str, Any], published: PublishedResults | None, folder: Path
) -> list[str]:
    theirs = published.session_three if published else {}
    rows = []
    for variable, c in summary["variables"].items():
        ours = [number(c["mbc_mean"], 3), number(c["rule_mean"], 3), _pct(c["difference_pct"])]
        row = [_label(variable), *ours, _p(c["p_value"]), c["lower_for"]]
        if published:
            t = theirs.get(variable)
            row += [number(t.mbc, 3), number(t.rule, 3), _pct(t.difference_pct),
                    _p(t.p_value)] if t else ["-"] * 4  # fmt: skip
        rows.append(row)
    header = ["Variable", "MBC", "RBC", "Diff. (%)", "p", "lower with MBC"]
    if published:
        header += ["published MBC", "published RBC", "published Diff. (%)", "published p"]
    arms = summary["arms"]
    n = len(summary["participants"])
    means = {
        arm: {v: c[f"{arm}_mean"] for v, c in summary["variables"].items() if v != COST}
        for arm in (MBC, RULE)
    }
    people = {v: (t.mbc, t.rule) for v, t in theirs.items()}
    bars = figures.variable_means(means, people, folder / "table4.png")
    source = f" Published: {published.source}." if published else ""
    return [
        "## Session 3: the controller against the rule-based robot (Table 4)",
        "",
        "Diff. (%) = (RBC - MBC) / 2 x 100, the difference as a share of the [-1, 1] range "
        "(positive: lower with the controller); p: paired t-test over participants; "
        f"lower with MBC: participants of {n}.{source}",
        "",
        *table(header, rows),
        "",
        f"Quits: {arms[MBC]['quits']} with the controller, {arms[RULE]['quits']} with the "
        f"rule-based robot; episodes skipped: {arms[MBC]['skips']} and {arms[RULE]['skips']}. "
        f"J relative to the rule-based robot: "
        f"{_pct(summary['variables'][COST]['relative_pct'])}% lower.",
        "",
        _image(folder, bars, "mean goals and emotions per arm"),
        "",
    ]


def _oracles(summary: Mapping[str, Any], folder: Path) -> list[str]:
    arms, versus = summary["arms"], summary["versus_rule"]
    rows = []
    for arm, values in arms.items():
        c = versus.get(arm, {}).get(COST)
        diff = [_pct(c["difference_pct"]), _pct(c["relative_pct"]), _p(c["p_value"])] if c else []
        lower = c["lower_for"] if c else "-"
        counts = [lower, values["quits"], values["skips"], number(values["episodes_mean"], 3)]
        rows.append([arm, number(values["J_mean"], 4), *(diff or ["-"] * 3), *counts])
    costs = {arm: [p["J"][arm] for p in _costs(summary)] for arm in arms}
    labels = [p["participant"] for p in summary["participants"]]
    plot = figures.paired_costs(costs, labels, folder / "costs.png")
    oracles = summary["oracles"]
    kept = oracles.get("gain_kept_pct") if oracles else None
    lines = [
        "## Every arm, and what model error costs",
        "",
        *table(
            [
                "arm",
                "mean J",
                "Diff. (%)",
                "J lower (%)",
                "p",
                "lower than rule",
                "quits",
                "skips",
                "episodes",
            ],
            rows,
        ),
        "",
    ]
    if oracles:
        lines += [
            f"The fitted-model controller keeps {_pct(kept)}% of the true-model controller's "
            f"J gain over the rule-based robot (J {number(oracles['J_rule'], 4)} rule, "
            f"{number(oracles['J_mbc'], 4)} fitted, {number(oracles['J_true_mbc'], 4)} true "
            f"model, {number(oracles['J_best_fixed'], 4)} best fixed policy in hindsight).",
            "",
        ]
    return [*lines, _image(folder, plot, "J per participant and arm"), ""]


def _costs(summary: Mapping[str, Any]) -> list[dict[str, Any]]:
    return [{"participant": p["participant"], "J": p["J_per_arm"]} for p in summary["participants"]]


def _identification(summary: Mapping[str, Any], published: PublishedResults | None) -> list[str]:
    ident = summary["identification"]
    strategies = ident["strategies"]
    ours = [("B + simplification", ident["train_mse_mean"], ident["test_mse_mean"])]
    ours += [
        (f"{s} (no simplification)", v["train_mse"], v["test_mse"]) for s, v in strategies.items()
    ]
    mse_rows = [[name, number(train, 3), number(test, 3)] for name, train, test in ours]
    mse = published.mse if published else {}
    paper2 = [[k, *(number(v, 3) for v in values)] for k, values in mse.items()]
    shares = [["B + simplification", _pct(100 * ident["share_identified_mean"]),
               _pct(100 * ident["share_algorithm1_mean"])]]  # fmt: skip
    shares += [[f"{s} (no simplification)", _pct(100 * v["share_identified"]),
                _pct(100 * v["share_algorithm1"])] for s, v in strategies.items()]  # fmt: skip
    identified = published.identified_pct if published else {}
    paper3 = [[k, *(_pct(v) for v in values)] for k, values in identified.items()]
    more = (
        ""
        if strategies
        else (
            " Only Approach B is fitted by default; `--strategies conventional,A` adds the others."
        )
    )
    return [
        "## Identification (Tables 2 and 3)",
        "",
        "Mean over participants; MSE over every measured state and data point of the "
        f"training and the test points (the authors' split).{more}",
        "",
        *table(["ours", "training MSE", "test MSE"], mse_rows),
        "",
        *([*table(["published", "conventional", "A", "B"], paper2), ""] if paper2 else []),
        "Share of the input model's parameters identified: ours with the honest verdict "
        "(structurally identifiable, |estimate| > 2 SE, near-best starts agree) and with the "
        f"authors' Algorithm 1{', beside the published Table 3 (Algorithm 1)' if paper3 else ''}.",
        "",
        *table(["ours", "identified (%)", "Algorithm 1 (%)"], shares),
        "",
        *([*table(["published", "conventional", "A", "B"], paper3), ""] if paper3 else []),
        f"Against the known truth: test MSE / the truth's own test MSE median "
        f"{number(ident['test_ratio_median'], 3)} (max {number(ident['test_ratio_max'], 3)}; "
        f"on the answers whose true value lies inside the scale "
        f"{number(ident['test_ratio_unclipped_median'], 3)}, max "
        f"{number(ident['test_ratio_unclipped_max'], 3)}); "
        f"identified parameters with the truth's sign "
        f"{_share(ident['sign_right_share'])}%; "
        f"median absolute error {number(ident['median_abs_error'], 3)}.",
        "",
    ]


def _stability(summary: Mapping[str, Any]) -> list[str]:
    counts = ", ".join(f"{n} {verdict}" for verdict, n in summary["stability"].items())
    return ["## Stability of the fitted models (`mmm check`)", "", f"Verdicts: {counts}.", ""]


def _trajectories(summary: Mapping[str, Any], directory: Path, folder: Path) -> list[str]:
    lines = ["## Trajectories in session 3 (like the paper's Figures 8-10)", ""]
    groups = _groups(summary["reported"])
    for entry in summary["participants"][:TRAJECTORY_PARTICIPANTS]:
        pid = entry["participant"]
        home = directory / "participants" / pid / "session3"
        states = {a: pd.read_csv(home / a / "true_states.csv") for a in (MBC, RULE)}
        inputs = {a: pd.read_csv(home / a / "sessions.csv") for a in (MBC, RULE)}
        inputs = {a: t[t["kind"].isin(states[a]["kind"].unique())] for a, t in inputs.items()}
        path = figures.trajectories(
            states, inputs, groups, summary["control_inputs"], pid, folder / f"{pid}.png"
        )
        lines += [_image(folder, path, f"session 3 of {pid}"), ""]
    return lines


def _groups(variables: Sequence[str]) -> list[tuple[str, list[str]]]:
    kinds = ("belief", "goal", "emotion")
    return [(k, [v for v in variables if v.startswith(f"{k}.")]) for k in kinds
            if any(v.startswith(f"{k}.") for v in variables)]  # fmt: skip


def _participants(summary: Mapping[str, Any]) -> list[str]:
    arms = list(summary["arms"])
    rows = []
    for p in summary["participants"]:
        costs = [number(p["J_per_arm"][a], 4) for a in arms]
        rows.append([p["participant"], p["seed"], " then ".join(p["order"]), *costs,
                     "yes" if p["quit"][MBC] else "no", "yes" if p["quit"][RULE] else "no",
                     p["stability"]])  # fmt: skip
    header = ["participant", "seed", "order", *(f"J {a}" for a in arms), "quit mbc", "quit rule"]
    return ["## Per participant", "", *table([*header, "stability"], rows), ""]
