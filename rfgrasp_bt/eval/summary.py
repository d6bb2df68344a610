"""The Markdown summary: the paper's Table I layout, distance per M and grasp efficiency, with the
paper's figures beside ours.

Every aggregate is computed from the stored results of the suite's trials only (in suite order), so a
resumed sweep and an uninterrupted one give the same tables. Measured timings sit in their own
section at the end, the one part that differs between two runs of the same suite.
"""

from __future__ import annotations

import statistics
from collections.abc import Iterable
from dataclasses import dataclass

from ..motion.grasp import GRASP_FAILURES
from .paper import PAPER_COMPLETION, PAPER_DISTANCE, PAPER_GENERALIZED, PAPER_GRASP_EFFICIENCY
from .spec import TrialResult, TrialSpec

__all__ = ["Group", "group_results", "render_summary", "distance_groups", "TIMING_HEADING"]

TIMING_HEADING = "## Timing"


@dataclass(frozen=True)
class Group:
    """The finished trials of one system in one scenario (or one M, for the distance table)."""

    system: str
    label: str
    key: str
    results: tuple[TrialResult, ...]
    planned: int

    @property
    def completed(self) -> int:
        return sum(r.completed for r in self.results)

    @property
    def distances(self) -> list[float]:
        """Travelled distance over successful trials, as in the paper's figure."""
        return [r.travelled_distance for r in self.results if r.completed]

    def distance_stats(self) -> tuple[float, float] | None:
        d = self.distances
        if not d:
            return None
        return statistics.fmean(d), (statistics.stdev(d) if len(d) > 1 else 0.0)


def _scenario_key(spec: TrialSpec) -> str:
    mn = spec.occlusions_distractors
    return f"M={mn[0]} N={mn[1]}" if mn else spec.scenario_name


def _m_key(spec: TrialSpec) -> str:
    mn = spec.occlusions_distractors
    return f"M={mn[0]}" if mn else spec.scenario_name


def group_results(specs: list[TrialSpec], results: dict[str, TrialResult], by: str = "scenario") -> list[Group]:
    """Groups in first-seen suite order; ``by`` is ``scenario`` (Table I columns) or ``distance`` (per M)."""
    keyfn = _scenario_key if by == "scenario" else _m_key
    planned: dict[tuple[str, str], list[TrialSpec]] = {}
    labels: dict[str, str] = {}
    for spec in specs:
        planned.setdefault((spec.system, keyfn(spec)), []).append(spec)
        labels[spec.system] = spec.label
    groups = []
    for (system, key), members in planned.items():
        done = tuple(results[s.trial_id] for s in members if s.trial_id in results)
        groups.append(Group(system, labels[system], key, done, len(members)))
    return groups


def distance_groups(specs: list[TrialSpec], results: dict[str, TrialResult]) -> list[Group]:
    return group_results(specs, results, by="distance")


def _paper_completion(system: str, spec: TrialSpec) -> str:
    mn = spec.occlusions_distractors
    if mn is not None and mn in PAPER_COMPLETION.get(system, {}):
        done, total = PAPER_COMPLETION[system][mn]
        return f"{done}/{total}"
    ref = PAPER_GENERALIZED.get(spec.scenario_name)
    if system == "rfgrasp" and mn is None and ref is not None:
        return f"{ref.completed}/{ref.trials}"
    return ""


def _paper_distance(system: str, spec: TrialSpec) -> tuple[float, float | None] | None:
    mn = spec.occlusions_distractors
    if mn is not None:
        return PAPER_DISTANCE.get(system, {}).get(mn[0])
    ref = PAPER_GENERALIZED.get(spec.scenario_name)
    if system == "rfgrasp" and ref is not None:
        return ref.distance_mean, ref.distance_std
    return None


def _fmt_distance(stats: tuple[float, float | None] | None, n: int | None = None) -> str:
    if stats is None:
        return "–"
    mean, std = stats
    text = f"{mean:.2f} ± {std:.2f}" if std is not None else f"{mean:.2f}"
    return f"{text} (n={n})" if n is not None else text


def _goal_lines(
    specs: list[TrialSpec],
    dcell: dict[tuple[str, str], Group],
    by_cell: dict[tuple[str, str], Group],
    columns: list[str],
) -> list[str]:
    """The project's goal on the paper's grid: RF-Grasp completes every trial, travels no more than the
    paper's RF-Grasp per M, and at most 0.6x the baseline's distance for M >= 3."""
    ours = [g for (system, _), g in by_cell.items() if system == "rfgrasp"]
    if not ours or not all(s.occlusions_distractors is not None for s in specs):
        return []
    done, total = sum(g.completed for g in ours), sum(g.planned for g in ours)
    checks = [f"- RF-Grasp completes every trial: {done}/{total} {'met' if done == total else 'NOT met'}"]
    for key in dict.fromkeys(g.key for (system, _), g in dcell.items() if system == "rfgrasp"):
        m = int(key.removeprefix("M="))
        stats = dcell[("rfgrasp", key)].distance_stats()
        paper = PAPER_DISTANCE["rfgrasp"].get(m)
        if stats is None or paper is None:
            continue
        verdict = "met" if stats[0] <= paper[0] else "NOT met"
        line = f"- {key}: RF-Grasp {stats[0]:.2f} m vs the paper's {paper[0]:.2f} m: {verdict}"
        base = dcell.get(("baseline", key))
        base_stats = base.distance_stats() if base else None
        if m >= 3 and base_stats and base_stats[0] > 0:
            ratio = stats[0] / base_stats[0]
            line += f"; {ratio:.2f}x the baseline (goal <= 0.6x): {'met' if ratio <= 0.6 else 'NOT met'}"
        checks.append(line)
    return ["### Against the goal", "", *checks, ""]


def _mean_std(values: list[float]) -> str:
    if not values:
        return "–"
    return f"{statistics.fmean(values):.2f} ± {statistics.stdev(values) if len(values) > 1 else 0.0:.2f}"


def _exploration_lines(
    specs: list[TrialSpec], results: dict[str, TrialResult], systems: list[str], labels: dict[str, str]
) -> list[str]:
    """Exploration travel per M (all finished trials) beside what the scenes ask: the start frame's green
    pixels and the straight-line lower bound of the tool's travel (recorded by the generator)."""
    by_key: dict[str, list[TrialResult]] = {}
    for spec in specs:
        if spec.trial_id in results:
            by_key.setdefault(_m_key(spec), []).append(results[spec.trial_id])
    if not any(r.scene for group in by_key.values() for r in group):
        return []
    header = ["Scenario", "start green px (median)", "travel lower bound (m)"]
    header += [f"{labels[s]} exploration (m)" for s in systems]
    rows = []
    for key, group in by_key.items():
        first_system = [r for r in group if r.spec["system"] == systems[0]]
        green = [r.scene["start_green_pixels"] for r in first_system if "start_green_pixels" in r.scene]
        bound = [r.scene["travel_lower_bound"] for r in first_system if "travel_lower_bound" in r.scene]
        row = [key, f"{statistics.median(green):.0f}" if green else "–", _mean_std(bound)]
        row += [_mean_std([r.exploration_distance for r in group if r.spec["system"] == s]) for s in systems]
        rows.append(row)
    title = "## Exploration (m, mean ± std over all finished trials) and what the scenes ask"
    return [title, "", *_table(header, rows), ""]


def _grasp_failure_lines(results: dict[str, TrialResult], systems: list[str], labels: dict[str, str]) -> list[str]:
    """Grasps that held nothing, by why, over all finished trials (none recorded: no section).

    Lifts per attempt count a neighbour lifted as a success; this table shows where the failed ones went.
    """
    reasons = [*GRASP_FAILURES, "refused"]
    rows = []
    for system in systems:
        mine = [r for r in results.values() if r.spec["system"] == system]
        counts = {why: sum(r.grasp_failures.get(why, 0) for r in mine) for why in reasons}
        if any(r.grasp_failures for r in mine):
            failed = sum(counts[why] for why in GRASP_FAILURES)
            row = [labels[system], str(sum(r.grasp_attempts for r in mine)), str(failed)]
            rows.append(row + [str(counts[why]) for why in reasons])
    if not rows:
        return []
    header = ["System", "attempts", "held nothing", *(why.replace("_", " ") for why in GRASP_FAILURES)]
    header.append("refused (no attempt)")
    return ["## Grasps that held nothing, by why (all finished trials)", "", *_table(header, rows), ""]


def _safety_lines(results: dict[str, TrialResult], systems: list[str], labels: dict[str, str]) -> list[str]:
    """Collisions (robot links touching anything but grasp contacts, the item in the jaws and covers), cover touches
    and errors, per system."""
    rows = []
    for system in systems:
        mine = [r for r in results.values() if r.spec["system"] == system]
        if not mine:
            continue
        collisions = sum(r.collisions for r in mine)
        rows.append(
            [
                labels[system],
                str(len(mine)),
                str(collisions),
                f"{collisions / len(mine):.2f}",
                str(sum(r.collisions > 0 for r in mine)),
                str(sum(r.cover_touches for r in mine)),
                str(sum(r.skill_exceptions > 0 for r in mine)),
                str(sum(r.status == "ERROR" for r in mine)),
            ]
        )
    header = [
        "System",
        "trials",
        "collisions",
        "per trial",
        "trials with any",
        "cover touches",
        "trials with a skill error",
        "ERROR",
    ]
    return ["## Collisions and errors", "", *_table(header, rows), ""]


def _realtime_lines(results: dict[str, TrialResult], systems: list[str], labels: dict[str, str]) -> list[str]:
    """Tick latency of the trials run in real time (none: no section)."""
    rows = []
    for system in systems:
        mine = [r for r in results.values() if r.spec["system"] == system and r.tick_latency_p99 is not None]
        if not mine:
            continue
        p99 = sorted(1e3 * float(r.tick_latency_p99 or 0.0) for r in mine)
        longest = max(1e3 * float(r.tick_latency_max or 0.0) for r in mine)
        rows.append([labels[system], str(len(mine)), f"{p99[len(p99) // 2]:.0f}", f"{p99[-1]:.0f}", f"{longest:.0f}"])
    if not rows:
        return []
    header = ["System", "real-time trials", "tick p99, median (ms)", "tick p99, worst (ms)", "longest tick (ms)"]
    return ["## Real-time ticks (compute counted against simulated time)", "", *_table(header, rows), ""]


def _table(header: list[str], rows: Iterable[list[str]]) -> list[str]:
    lines = ["| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    lines += ["| " + " | ".join(row) + " |" for row in rows]
    return lines


def render_summary(
    specs: list[TrialSpec], results: dict[str, TrialResult], title: str, preamble: list[str] | None = None
) -> str:
    """The whole summary page as Markdown."""
    finished = sum(s.trial_id in results for s in specs)
    lines = [f"# {title}", ""]
    lines += list(preamble or [])
    lines += [f"Trials finished: {finished} of {len(specs)}.", ""]
    systems = list(dict.fromkeys(s.system for s in specs))
    labels = {s.system: s.label for s in specs}
    first_spec = {(s.system, _scenario_key(s)): s for s in reversed(specs)}
    first_m_spec = {(s.system, _m_key(s)): s for s in reversed(specs)}
    finished_results = {s.trial_id: results[s.trial_id] for s in specs if s.trial_id in results}

    # Completion (Table I) ------------------------------------------------------------------------
    groups = group_results(specs, finished_results)
    columns = list(dict.fromkeys(g.key for g in groups))
    by_cell = {(g.system, g.key): g for g in groups}
    lines += ["## Completion (Table I: completed / finished trials; paper in brackets)", ""]
    rows = []
    for system in systems:
        row = [labels[system]]
        total_done = total_n = 0
        for col in columns:
            g = by_cell.get((system, col))
            if g is None:
                row.append("–")
                continue
            paper = _paper_completion(system, first_spec[(system, col)])
            total_done, total_n = total_done + g.completed, total_n + len(g.results)
            row.append(f"{g.completed}/{len(g.results)}" + (f" ({paper})" if paper else ""))
        row.append(f"{total_done}/{total_n}")
        rows.append(row)
    lines += _table(["System", *columns, "All"], rows) + [""]

    # Travelled distance -----------------------------------------------------------------------------
    dgroups = distance_groups(specs, finished_results)
    dkeys = list(dict.fromkeys(g.key for g in dgroups))
    dcell = {(g.system, g.key): g for g in dgroups}
    lines += ["## Travelled distance until the target is grasped (m, mean ± std over completed trials)", ""]
    header = ["Scenario"]
    for system in systems:
        header += [labels[system], "paper"]
    compare = "rfgrasp" in systems and "baseline" in systems
    if compare:
        header.append("RF-Grasp / Baseline")
    rows = []
    for key in dkeys:
        row = [key]
        for system in systems:
            g = dcell.get((system, key))
            if g is None:
                row += ["–", "–"]
                continue
            row.append(_fmt_distance(g.distance_stats(), len(g.distances)))
            row.append(_fmt_distance(_paper_distance(system, first_m_spec[(system, key)])))
        if compare:
            ours, theirs = dcell.get(("rfgrasp", key)), dcell.get(("baseline", key))
            a = ours.distance_stats() if ours else None
            b = theirs.distance_stats() if theirs else None
            row.append(f"{a[0] / b[0]:.2f}" if a and b and b[0] > 0 else "–")
        rows.append(row)
    lines += _table(header, rows) + [""]

    lines += _goal_lines(specs, dcell, by_cell, columns)

    # Grasp efficiency ------------------------------------------------------------------------------
    lines += ["## Grasp efficiency (successful / all grasps, over trials whose exploration succeeded)", ""]
    rows = []
    for system in systems:
        mine = [r for r in finished_results.values() if r.spec["system"] == system and r.exploration_succeeded]
        attempts = sum(r.grasp_attempts for r in mine)
        successes = sum(r.grasp_successes for r in mine)
        eff = f"{100 * successes / attempts:.0f}% ({successes}/{attempts})" if attempts else "–"
        paper = PAPER_GRASP_EFFICIENCY.get(system)
        rows.append([labels[system], eff, f"{len(mine)}", f"{100 * paper:.0f}%" if paper is not None else "–"])
    lines += _table(["System", "efficiency", "trials", "paper"], rows) + [""]
    lines += _grasp_failure_lines(finished_results, systems, labels)

    lines += _exploration_lines(specs, finished_results, systems, labels)
    lines += _safety_lines(finished_results, systems, labels)
    lines += _realtime_lines(finished_results, systems, labels)

    # Failures ----------------------------------------------------------------------------------------
    failed = [(s, finished_results[s.trial_id]) for s in specs if s.trial_id in finished_results]
    failed = [(s, r) for s, r in failed if not r.completed]
    lines += [f"## Trials not completed ({len(failed)})", ""]
    if failed:
        rows = [
            [s.label, s.scenario_name, str(s.seed), r.status, str(r.collisions), (r.failure or "").replace("|", "\\|")]
            for s, r in failed
        ]
        lines += _table(["System", "scenario", "seed", "status", "collisions", "reason"], rows)
    else:
        lines.append("None.")
    lines.append("")

    # Timing ------------------------------------------------------------------------------------------
    lines += [TIMING_HEADING + " (measured on this machine; differs from run to run)", ""]
    rows = []
    for system in systems:
        mine = [r for r in finished_results.values() if r.spec["system"] == system]
        if not mine:
            continue
        rows.append(
            [
                labels[system],
                f"{statistics.median(r.wall_time for r in mine):.1f}",
                f"{statistics.median(r.planning_time for r in mine):.2f}",
                f"{statistics.fmean(r.replans for r in mine):.1f}",
                f"{statistics.median(r.sim_time for r in mine):.1f}",
            ]
        )
    lines += _table(
        [
            "System",
            "wall time / trial (s, median)",
            "planning time (s, median)",
            "replans (mean)",
            "simulated time (s, median)",
        ],
        rows,
    )
    return "\n".join(lines) + "\n"
