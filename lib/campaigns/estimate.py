"""What a campaign costs on N cores: the estimate of a table's jobs from the cost model
(campaigns/estimate), the estimate of the study's plan as it is run (method c's law points
and the rounds that bring each law to its targets, lib.study.catalogue's roles) and the
discrete-event replay of the committed results' measured costs on N cores.

The schedule is list scheduling with the longest remaining chain first
(lib.campaigns.wall_time), as a cluster with N free cores runs a dependency graph: the
wall time is never below the critical path, the longest chain of jobs that wait for one
another, however many cores.
"""
from __future__ import annotations

import math
import os

from lib.campaigns import batch, slurmscripts as slurm
from lib.campaigns.slurmqueue import SlurmError
from lib.physics import params
from lib.run import h5schema
from lib.study import catalogue, cost, frictionmethods, results

__all__ = ["wall_time", "critical_chain", "table_lines", "study_graph", "study_estimate", "study_lines", "TARGET_WALL_S",
           "TARGET_CORE_H", "ROUND_S"]

job_cost = cost.job_cost


def _tails(costs, after):
    """({job: [jobs it waits for]}, {job: cost of the longest chain from its start to the end
    of the campaign (s)}, {job: [jobs waiting for it]}), checking names and cycles."""
    after = {j: list(after.get(j, ())) if after else [] for j in costs}
    for j, deps in after.items():
        for d in deps:
            if d not in costs:
                raise SlurmError(f"job {j!r} waits for {d!r}, which is not a job of the campaign")
    users = {j: [k for k in costs if j in after[k]] for j in costs}
    tail = {}

    def chain(j, seen=()):
        if j in seen:
            raise SlurmError(f"dependency cycle through {j!r}")
        if j not in tail:
            tail[j] = costs[j] + max((chain(k, seen + (j,)) for k in users[j]), default=0.0)
        return tail[j]

    for j in costs:
        chain(j)
    return after, tail, users

def critical_chain(costs, after=None):
    """The jobs of the campaign's longest chain (its critical path), first to last:
    ``costs`` {job: s}, ``after`` {job: [jobs it waits for]} as in :func:`wall_time`."""
    _, tail, users = _tails(costs, after)
    if not costs:
        return []
    j = max(costs, key=lambda k: tail[k])
    chain = [j]
    while users[j]:
        j = max(users[j], key=lambda k: tail[k])
        chain.append(j)
    return chain

def wall_time(costs, after=None, cores=2):
    """Expected wall time (s) of a campaign on ``cores`` cores and its critical path (s).

    ``costs``: {job: seconds}; ``after``: {job: [jobs it waits for]} (a ramp after its run).
    List scheduling as a cluster would run it: whenever a core is free, the ready job with the
    longest chain still behind it starts (critical path first). Returns (wall, critical path);
    the wall time is never below the critical path, however many cores."""
    if cores < 1:
        raise SlurmError(f"--cores must be at least 1, got {cores}")
    after, tail, _ = _tails(costs, after)
    critical = max(tail.values(), default=0.0)
    done_at, running, t = {}, [], 0.0
    waiting = set(costs)
    free = cores
    while waiting or running:
        ready = sorted((j for j in waiting if all(d in done_at for d in after[j])),
                       key=lambda j: -tail[j])
        while free and ready:
            j = ready.pop(0)
            waiting.discard(j)
            running.append((t + costs[j], j))
            free -= 1
        running.sort()
        t, j = running.pop(0)
        done_at[j] = t
        free += 1
    return t, critical

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def continues(p):
    """True if the row ``p`` continues its ``init=`` result at that result's slope
    (lib.study.catalogue.is_continuation): a profile run, the start of the mixture's law."""
    try:
        theta = h5schema.read_run(p["init"]).attrs["theta"]
    except (OSError, KeyError, ValueError):
        return False            # not there yet: planned as a friction-law run would be
    return catalogue.is_continuation(dict(p, init_theta=theta))


def law_job(job):
    """'law run at <theta> deg', or 'continued at <theta> deg' for a continuation (it shares
    its run's slope): what a law job is called in the listing and the critical path."""
    how = "continued at" if job.params.get("description") else "law run at"
    return f"{how} {job.params['theta']:g} deg"


def table_lines(table, cores=2, rate=None, laws=False, ramps=False, ramp_theta=params.THETA0,
                ramp_to=params.RAMP_TO, ramp_rate=params.RAMP_RATE, left_dir=None):
    """The lines campaigns/estimate prints for ``table`` (its docstring says what they are):
    one per job, then the critical path, the totals and the SLURM settings. ValueError with
    one line on bad input."""
    out = []
    calibrated = rate is None
    if calibrated:
        rate = cost.calibrated_rate()
    elif rate <= 0:
        raise ValueError(f"--rate must be positive, got {rate:g}")
    if left_dir is not None and not os.path.isdir(left_dir):
        raise ValueError(f"--left {left_dir!r} is not a results folder")

    def left(p, path):
        """Core-seconds still to pay for job ``p`` whose result would be ``path``."""
        if left_dir is None:
            return job_cost(p, rate)[2]
        if results.state(path)[1] == "complete" or results.failed_before(path):
            return 0.0
        return batch.cost_left(p, path, rate)
    if cores < 1:
        raise ValueError(f"--cores must be at least 1, got {cores}")
    costs, after, longest_chunk = {}, {}, 0.0
    try:
        rows = [(number, row, batch.job_params(row)) for number, row in batch.read_table(table)]
        # a row that a later row continues (init= its result) starts no law: its continuation does
        continued = {os.path.basename(p["init"]) for _, _, p in rows}
        for number, row, p in rows:
            n, steps, sec = job_cost(p, rate)
            longest_chunk = max(longest_chunk, sec * p["progressEvery"])
            path = os.path.join(left_dir or ".", batch.job_name(row, p) + ".h5")
            sec = left(p, path)
            costs[f"line {number}"] = sec
            out.append(f"line {number}: Dr={p['Dr']:g} Sr={p['Sr']:g} theta={p['theta']:g} H={p['H']:g}: "
                  f"{n} grains, {steps:.3g} steps (tEnd={p['tEnd']:g}), {sec / 3600:.2f} core-h"
                  + (" (done)" if left_dir and sec == 0 else ""))
            law_start = (laws and frictionmethods.is_start_slope(p["theta"])
                         and os.path.basename(path) not in continued
                         and (not p["init"] or continues(p)))
            if law_start and left_dir and results.complete(path):
                # planned from the result, as campaigns/friction plans it
                src = os.path.join(os.path.relpath(os.path.abspath(left_dir), ROOT),
                                   os.path.basename(path))
                for job in frictionmethods.plan_folder(
                        [(src, h5schema.read_run(path).attrs)], left_dir,
                        frictionmethods.CAMPAIGN, batch.result_name, results.outcome):
                    q = batch.job_params(batch.table_row(job.params))
                    c = left(q, os.path.join(left_dir, job.out))
                    costs[f"law {number} {law_job(job)}"] = c
                    out.append(f"  {law_job(job)}: {c / 3600:.2f} core-h" + (" (done)" if c == 0 else ""))
            elif law_start and not (left_dir and results.state(path)[1]):
                # the run is not there yet: its law as campaigns/friction will plan it
                for job in frictionmethods.plan(path, p, batch.result_name,
                                                frictionmethods.CAMPAIGN):
                    c = job_cost(params.validate(dict(job.params)), rate)[2]
                    costs[f"law {number} {law_job(job)}"] = c
                    after[f"law {number} {law_job(job)}"] = [f"line {number}"]
                    out.append(f"  {law_job(job)}: {c / 3600:.2f} core-h after line {number}")
            if ramps and abs(p["theta"] - ramp_theta) < 1e-6:
                r = cost.ramp_cost(p, ramp_rate, ramp_to, rate)
                costs[f"ramp {number}"] = r
                after[f"ramp {number}"] = [f"line {number}"]
                out.append(f"  ramp {p['theta']:g} -> {ramp_to:g} deg at {ramp_rate:g} deg/t0: "
                      f"{r / 3600:.2f} core-h after line {number}")
    except OSError as err:
        raise ValueError(str(err)) from None
    if not costs:
        raise ValueError(f"{table} has no rows")
    total = sum(costs.values())
    wall, critical = wall_time(costs, after, cores)
    chain = critical_chain(costs, after)
    run_costs = [c for k, c in costs.items() if k.startswith("line")]
    source = ("the median the committed runs reached, lib.study.cost.calibrated_rate" if calibrated
              else "--rate")
    out.append(f"at {rate:.3g} particle-steps/s per core ({source}); critical path: "
          + " -> ".join(f"{j} ({costs[j] / 3600:.2f} h)" for j in chain))
    out.append(f"{len(run_costs)} jobs{f' + {len(after)} after their runs' if after else ''}: "
          f"{total / 3600:.2f} core-hours, about {wall / 3600:.2f} h wall on {cores} cores "
          f"(at most; detectSteady=1 jobs stop earlier); critical path {critical / 3600:.2f} h")
    # more cores than this cannot shorten the campaign below its critical path
    useful = next(n for n in range(1, len(costs) + 1)
                  if wall_time(costs, after, n)[0] <= critical * 1.0001)
    lead = slurm.checkpoint_lead(longest_chunk)
    out.append(f"SLURM: --time {slurm.format_time(slurm.choose_time(max(run_costs), lead))} covers the "
          f"longest row at the cap (x1.25 + {lead} s checkpoint lead + 5 min); "
          f"--array-limit {useful} reaches the critical path (more cores do not help)")
    return out


# --- the study's plan as it is run, and the replay of its committed results ---------------

#: the study's target on a cluster: the whole paper from an empty folder in at most an hour
#: of wall time on 64 cores, and at most 10 core-hours of work
TARGET_WALL_S, TARGET_CORES, TARGET_CORE_H = 3600.0, 64, 10.0
#: s, one planning job between two rounds (campaigns/friction --slurm: SLURM's start of a job
#: after its dependency, then reading the folder and submitting; measured on the one-node
#: test cluster, docs/cluster.md)
ROUND_S = 30.0
#: the roles of the plan that is run (method c and its rounds to the targets); ramps (methods
#: a and b) are the comparison of methods, not the plan
PLAN_ROLES = ("profile", "replica", "continued", "law", "law-continued", "below", "extension")
#: correlation times of v_x (the result's tau_vx, lib.run.summary) a part of a split extension
#: runs before it averages: a restart from a perturbed copy of the state shares its slow
#: modes (the large grains' swings) with the other parts until then
DECORRELATE_TAUS = 2.0
#: parts an extension is split into in the estimate's widest plan (its longest, 6450 t0 of
#: D_r 8, S_r 3/4 at 17 deg, then takes about as long as a law run)
SPLIT = 4


def split_extension(cost_s, t_reached, tau, parts):
    """[s]: the costs of the ``parts`` pieces that replace one extension run of ``cost_s``
    seconds over ``t_reached`` t0 (averaged whole), run side by side from copies of its start
    state: each averages t_reached/parts after DECORRELATE_TAUS x ``tau`` (t0, its v_x
    correlation time; at most t_reached: a meaningless tau, as a drifting flow gives, costs
    one whole extension per part). The same averaging in all, for parts x that decorrelation
    more work; a projection, since chute.py has no perturbed restart to measure it with."""
    if not (isinstance(parts, int) and parts >= 2):
        raise ValueError(f"parts must be a whole number >= 2, got {parts!r}")
    if not (t_reached > 0 and math.isfinite(cost_s)):
        return [cost_s / parts] * parts
    decor = min(DECORRELATE_TAUS * tau, t_reached) if math.isfinite(tau) and tau > 0 else 0.0
    return [cost_s * (t_reached / parts + decor) / t_reached] * parts


def study_graph(entries, measure="wall", rate=None, from_deposit=None, below_first=False,
                split=None):
    """({job: s}, {job: [jobs it waits for]}) of the plan that is run, from catalogue
    ``entries`` (lib.study.catalogue) of the roles PLAN_ROLES.

    ``from_deposit``: None for the chain as it is run; a factor f for the plan with
    independent starts (lib.study.startplans): each law run of a mixture's first round (role
    'law', started from its profile row) starts from the deposit instead, at once, and costs
    f times what it cost after the profile row (the measured ratio,
    lib.study.startplans.work_factor). ``below_first``: a mixture's first run below starts
    with its law runs, from its start state, instead of after the round that finds the law
    short (every law that has one needed it: the plan then pays it before knowing).
    ``split``: each extension runs as that many parts side by side (:func:`split_extension`),
    named '<extension> [part i/k]', each waiting for what the extension waited for.

    ``measure``: 'wall' each result's measured wall time (its ``wall_time`` attribute, s);
    'work' its work by the cost model at the time it reached (Entry.work, the calibrated rate
    or ``rate``); 'cap' the cost model at its job's tEnd cap (what campaigns/estimate assumes
    before a run has stopped). A job waits for its start state (Entry.start); a mixture's
    run below its start slope (role 'below', lib.study.frictionmethods.below) for a planning
    job after every law run of the mixture (the round that finds the law short), its
    extensions for one after its first run below, a second run below for one after its
    extensions (lib.study.laws.target_plan's rounds); each planning job costs
    ROUND_S and is named 'plan: ...'."""
    if measure not in ("wall", "work", "cap"):
        raise ValueError(f"measure must be wall, work or cap, got {measure!r}")
    plan = [e for e in entries if e.kind == "run" and e.role in PLAN_ROLES]
    names = {e.name + ".h5": e.name for e in plan}
    rows = {e.name + ".h5" for e in plan if e.role in ("profile", "continued")}
    costs, after = {}, {}
    for e in plan:
        if measure == "wall":
            c = float(e.attrs.get("wall_time", math.nan))
        elif measure == "work":
            c = e.work if rate is None else cost.work_seconds(e.attrs, rate)
        else:
            p = params.defaults({s.name: e.attrs[s.name] for s in params.SPEC
                                 if s.name in e.attrs})
            c = cost.job_cost(p, rate or cost.calibrated_rate())[2]
        costs[e.name] = c if math.isfinite(c) else 0.0
        after[e.name] = [names[e.start]] if e.start in names else []
        if from_deposit is not None and e.role == "law" and e.start in rows:
            costs[e.name] *= from_deposit
            after[e.name] = []
    by_mix = {}
    for e in plan:
        by_mix.setdefault(e.mixture, []).append(e)
    for mix, es in by_mix.items():
        laws = [e.name for e in es if e.role in ("law", "law-continued")]
        below = sorted((e for e in es if e.role == "below"), key=lambda e: -e.theta)
        ext = [e.name for e in es if e.role == "extension"]
        tag = params.mixture_name(*mix)
        prev = laws
        for k, b in enumerate(below):
            if below_first and k == 0:      # with the law runs: what follows waits for all
                prev = list(prev) + [b.name]
            else:
                key = f"plan: {tag} round {k + 1}"
                costs[key], after[key] = ROUND_S, list(prev)
                after[b.name].append(key)
            if k == 0 and ext:
                key = f"plan: {tag} extensions"
                costs[key], after[key] = ROUND_S, list(prev) if below_first else [b.name]
                for x in ext:
                    after[x].append(key)
                prev = ext
            elif not (below_first and k == 0):
                prev = [b.name]
        if ext and not below:
            key = f"plan: {tag} extensions"
            costs[key], after[key] = ROUND_S, list(laws)
            for x in ext:
                after[x].append(key)
    if split is not None:
        for e in plan:
            if e.role != "extension":
                continue
            tau = float((getattr(e.run, "summary", None) or {}).get("tau_vx", math.nan))
            pieces = split_extension(costs.pop(e.name), e.t_reached, tau, split)
            waits = after.pop(e.name)
            names_of = [f"{e.name} [part {i + 1}/{split}]" for i in range(split)]
            for n, c in zip(names_of, pieces):
                costs[n], after[n] = c, list(waits)
            for deps in after.values():
                if e.name in deps:
                    deps.remove(e.name)
                    deps += names_of
    return costs, after


def study_estimate(entries, cores, measure="wall", rate=None, from_deposit=None,
                   below_first=False, split=None):
    """{'wall', 'critical', 'core_h', 'chain', 'jobs'} of the plan (:func:`study_graph`, with
    independent starts if ``from_deposit``) on ``cores`` cores: wall time and critical path
    (s), core-hours (the planning jobs left out), the critical chain [(job, s)] first to
    last, the number of runs."""
    costs, after = study_graph(entries, measure, rate, from_deposit, below_first, split)
    wall, critical = wall_time(costs, after, cores)
    chain = critical_chain(costs, after)
    runs = {k: c for k, c in costs.items() if not k.startswith("plan: ")}
    return {"wall": wall, "critical": critical, "core_h": sum(runs.values()) / 3600,
            "chain": [(j, costs[j]) for j in chain], "jobs": len(runs)}


def study_lines(folder, cores=(16, 64, 256), rate=None, cat=None, from_deposit=None):
    """The lines campaigns/estimate --study prints: for the committed results of ``folder``
    (the paper's by default; or its catalogue ``cat``, read already), the plan that is run by
    the cost model at the caps and at the time each run reached, and the replay of the
    measured wall times, on each of ``cores``; the critical chain (t0 and minutes of each
    run); the verdict against the target; with ``from_deposit`` (the measured work factor of
    a law point started from the deposit, lib.study.startplans.work_factor) the same plan
    with independent starts, by the cost model at the time each run reached."""
    cat = catalogue.read(folder) if cat is None else cat
    by = {e.name: e for e in cat}
    out = []
    labels = {"cap": "cost model at the caps (before a run stops)",
              "work": "cost model at the time each run reached (Entry.work)",
              "wall": "replay of the measured wall times"}
    res = {}
    for measure in ("cap", "work", "wall"):
        for n in cores:
            r = res[measure, n] = study_estimate(cat, n, measure, rate)
            out.append(f"{measure:4s} on {n:3d} cores: {r['wall'] / 3600:.2f} h wall, critical "
                       f"path {r['critical'] / 3600:.2f} h, {r['core_h']:.1f} core-h "
                       f"({r['jobs']} runs; {labels[measure]})")
    def steps(chain):
        """A critical chain [(job, s)] as text: each run's role, mixture, slope, t0 and minutes
        (a part of a split extension: its extension's, and which part)."""
        def one(j):
            base, _, part = j.partition(" [part ")
            if base not in by:
                return j
            e = by[base]
            return (f"{e.role} {params.mixture_name(*e.mixture)} {e.theta:g} deg, "
                    + (f"part {part[:-1]} of {e.t_reached:.0f} t0" if part
                       else f"{e.t_reached:.0f} t0"))
        return " -> ".join(f"{one(j)}, {s / 60:.0f} min" for j, s in chain)

    for measure in ("work", "wall"):
        out.append(f"critical chain ({measure}): " + steps(res[measure, cores[0]]["chain"]))
    r = res.get(("work", TARGET_CORES)) or study_estimate(cat, TARGET_CORES, "work", rate)
    w = res.get(("wall", TARGET_CORES)) or study_estimate(cat, TARGET_CORES, "wall", rate)
    t0 = sum(by[j].t_reached for j, _ in r["chain"] if j in by)
    out.append(f"target: <= {TARGET_WALL_S / 3600:g} h wall on {TARGET_CORES} cores and <= "
               f"{TARGET_CORE_H:g} core-h: the plan needs {r['wall'] / 3600:.2f} h "
               f"({r['wall'] / TARGET_WALL_S:.1f}x; replayed {w['wall'] / 3600:.2f} h) and "
               f"{r['core_h']:.1f} core-h ({r['core_h'] / TARGET_CORE_H:.1f}x); the floor is "
               f"the critical chain, {t0:.0f} t0 of simulated time in a row "
               f"({r['critical'] / 60:.0f} min at the calibrated rate), which no number of "
               f"cores shortens")
    if from_deposit is not None:
        ind = study_estimate(cat, TARGET_CORES, "work", rate, from_deposit)
        out.append(f"independent starts (first-round law points from the deposit, "
                   f"{from_deposit:.2f}x their work after the profile row): on {TARGET_CORES} "
                   f"cores {ind['wall'] / 3600:.2f} h wall, critical path "
                   f"{ind['critical'] / 3600:.2f} h ({r['critical'] / ind['critical']:.2f}x "
                   f"shorter), {ind['core_h']:.1f} core-h; critical chain: " + steps(ind["chain"]))
        both = study_estimate(cat, TARGET_CORES, "work", rate, from_deposit, below_first=True)
        out.append(f"independent starts and each run below with the first round: on "
                   f"{TARGET_CORES} cores {both['wall'] / 3600:.2f} h wall, critical path "
                   f"{both['critical'] / 3600:.2f} h ({r['critical'] / both['critical']:.2f}x "
                   f"shorter), {both['core_h']:.1f} core-h; critical chain: "
                   + steps(both["chain"]))
        wide = study_estimate(cat, TARGET_CORES, "work", rate, from_deposit, below_first=True,
                              split=SPLIT)
        out.append(f"and each extension as {SPLIT} parts side by side (projected: each part "
                   f"first decorrelates for {DECORRELATE_TAUS:g} tau_vx): on {TARGET_CORES} "
                   f"cores {wide['wall'] / 3600:.2f} h wall, critical path "
                   f"{wide['critical'] / 3600:.2f} h ({r['critical'] / wide['critical']:.2f}x "
                   f"shorter), {wide['core_h']:.1f} core-h; critical chain: "
                   + steps(wide["chain"]))
    return out
