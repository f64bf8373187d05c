"""The items audit (`readkit items`): every item on every class it fits, for each team and view.

1. load     the roster and the item file (readkit.inputs.items.load_items; a bad file: ValueError).
2. jobs     one per class × team bare (rendered once, shared by every item on that class) and one
            per item × class × team worn (readkit.audit.item_jobs.Worn: what the item adds, merged
            with its class's bare job where it runs); silhouettes in each subject's first-team job.
3. run      tasks (readkit.audit.item_tasks): the bare jobs, then one task per item × class that
            renders its jobs and runs the item checks (readkit.analyzers.item_analyzers) on it,
            graded with the item file's [thresholds] over the checks' defaults (the roster's team
            check, run inside the item team check, with the roster's grading); in-process, or on
            dask.distributed workers (readkit.audit.item_cluster, started in the background while
            1-2 run). A task that fails is that item's (or class's) error entry, the others go on.
4. collect  the findings and renders as each result arrives, their arrays (renders, evidence
            pictures) put in a spool file at once (readkit.report.spool): what the client keeps in
            memory is the small records, so a run of thousands of items fits one machine; one
            error finding per check for each (item, class) in error.
5. report   readkit.report.json_report.build_report: keys item::class::team::view::id.
"""
from __future__ import annotations

import time
from pathlib import Path

from readkit import __version__
from readkit.analyzers import item_analyzers
from readkit.analyzers.base import Measurement
from readkit.analyzers.items_base import subject
from readkit.audit.analyze import error_finding
from readkit.audit.item_jobs import class_job, eta_label, item_job
from readkit.audit.item_tasks import analysis_context, bare_needed, bare_task, bases_of, split_jobs, subject_task
from readkit.audit.result import AuditResult
from readkit.inputs.items import load_items
from readkit.inputs.roster import load_roster
from readkit.messages import one_line, relative_text
from readkit.report.json_report import build_report, json_clean, load_report
from readkit.report.spool import Spool, spool_arrays


def plan_jobs(roster, item_file) -> tuple[list, dict]:
    """(jobs, errors): errors maps (item or None, class) -> the one-line reason a job could not be
    built (an unreadable item, a class whose mesh is missing)."""
    views, sizes = list(item_file.views), list(roster.silhouette_sizes)
    teams = roster.team_names
    used = sorted({c for it in item_file.items.values() if it.error is None for c in it.classes},
                  key=roster.class_names.index)
    jobs, errors = [], {}
    for cls in roster.class_names:               # every bare silhouette (nearest-class search), frames where worn
        for i, team in enumerate(teams):
            if cls not in used and i:
                continue
            try:
                jobs.append(class_job(roster, cls, team, views if cls in used else [], sizes if i == 0 else [],
                                      silhouette_views=views))
            except ValueError as exc:
                errors[(None, cls)] = one_line(exc)
    for it in item_file.items.values():
        for cls in it.classes:
            if it.error is not None:
                errors[(it.name, cls)] = it.error
                continue
            if (None, cls) in errors:
                errors[(it.name, cls)] = errors[(None, cls)]
                continue
            for team in teams:
                try:
                    jobs.append(item_job(roster, it, cls, team))
                except ValueError as exc:
                    errors[(it.name, cls)] = one_line(exc)
    return jobs, errors


def iter_tasks_in_process(bare_jobs, subjects: dict, context, progress=None):
    """Yield ("bare", index, result, None) for each bare job, then ("subject", subject, result or
    None, failure reason or None) for each subject, one after another (item_tasks)."""
    total, done, t0 = len(bare_jobs) + len(subjects), 0, time.perf_counter()
    bare = []
    for i, job in enumerate(bare_jobs):
        bare.append(bare_task(job))
        done += 1
        if progress:
            progress("render", done, total, eta_label(done, total, t0, job.subject, time.perf_counter()))
        yield "bare", i, bare[-1], None
    for subj, worn in subjects.items():
        try:
            out = ("subject", subj, subject_task(worn, [bare_jobs[k] for k in bases_of(bare_jobs, worn)],
                                                 [bare[k] for k in bare_needed(bare_jobs, worn[0].cls)], context), None)
        except (KeyboardInterrupt, SystemExit, MemoryError):
            raise
        except Exception as exc:
            out = ("subject", subj, None, f"{type(exc).__name__}: {one_line(exc)}")
        done += 1
        if progress:
            progress("render", done, total, eta_label(done, total, t0, subj, time.perf_counter()))
        yield out


def run_items(items_path, roster_path, *, scheduler=None, workers: int | None = None, in_process: bool = False,
              baseline=None, progress=None, client=None) -> AuditResult:
    """Audit an item file on a roster (module docstring). scheduler: a dask scheduler address;
    workers: LocalCluster worker processes (default: one per core); client: an open
    dask.distributed Client to use instead; in_process: no Dask."""
    t0 = time.perf_counter()
    timings: dict[str, float] = {}
    connection = None
    if not in_process and client is None:
        from readkit.audit.item_cluster import Connection

        connection = Connection(scheduler, workers)          # starts while the inputs load
    try:
        roster_path, items_path = Path(roster_path), Path(items_path)
        roster = load_roster(roster_path, check_meshes=False)
        item_file = load_items(items_path, roster)
        base_doc = None if baseline is None else (baseline if isinstance(baseline, dict) else load_report(baseline))
        analyzers = item_analyzers()
        jobs, errors = plan_jobs(roster, item_file)
        bare_jobs, subjects = split_jobs(jobs)
        subjects = {s: js for s, js in subjects.items() if (js[0].item, js[0].cls) not in errors}
        context = analysis_context(roster, item_file)
        timings["load"] = time.perf_counter() - t0

        t = time.perf_counter()
        if in_process:
            stream = iter_tasks_in_process(bare_jobs, subjects, context, progress)
        else:
            from readkit.audit.item_cluster import iter_tasks_on_dask

            if connection is not None:
                client = connection.client()
                timings["cluster_wait"] = time.perf_counter() - t
            stream = iter_tasks_on_dask(bare_jobs, subjects, context, client, progress)
        measurements, renders = collect(stream, bare_jobs, subjects, errors, Spool())
        timings["render_and_analyze"] = time.perf_counter() - t
    finally:
        if connection is not None:
            t = time.perf_counter()
            connection.close()
            timings["cluster_close"] = time.perf_counter() - t
            if connection.seconds is not None:
                timings["cluster_start"] = connection.seconds
    for cid in analyzers:               # every (item, class) with an error: one error finding per check
        for (item, cls), reason in sorted(errors.items(), key=lambda kv: (kv[0][0] or "", kv[0][1])):
            if item is not None:
                measurements.append(error_finding(cid, subject(item, cls), reason))
    for m in measurements:
        if m.reason:
            m.reason = relative_text(m.reason, items_path.parent)
    settings = {"roster": roster.name, "roster_file": roster_path.name,
                "items": {n: {"kind": it.kind, "classes": list(it.classes), "mesh": it.mesh_ref}
                          for n, it in item_file.items.items()},
                "views": list(item_file.views), "silhouette_sizes": list(roster.silhouette_sizes),
                "teams": roster.team_names, "checks": list(analyzers), "palette": list(item_file.palette_hex),
                "limits": item_file.limits,
                "thresholds": {cid: {m: t.to_dict() for m, t in context.grading(a).items()} for cid, a in analyzers.items()},
                "quality": roster.quality.to_dict(), "readkit_version": __version__,
                "jobs": len(jobs)}
    report = build_report(item_file.name, items_path.name, measurements, timings, settings, base_doc)
    report["source"] = "items"
    timings["total"] = time.perf_counter() - t0
    report["timings"] = json_clean(timings, 4)
    return AuditResult(report=report, measurements=measurements, renders=renders, analyzers=analyzers)


def collect(stream, bare_jobs, subjects: dict, errors: dict, spool: Spool | None = None) -> tuple[list[Measurement], dict]:
    """(findings, renders) from the tasks' results; a subject whose task failed, or whose class's
    bare render failed, gets its reason in `errors` (modified) instead. With a spool, the renders
    and the findings' evidence arrays are kept in it as they arrive (spool_arrays), not in memory."""
    def keep(x):
        return x if spool is None else spool_arrays(x, spool)

    measurements, renders = [], {}
    for kind, key, res, why in stream:
        if kind == "bare":
            cls = bare_jobs[key].cls
            if why is not None or "error" in res:
                errors.setdefault((None, cls), why or res["error"])
            else:
                renders.update(keep(res["renders"]))
            continue
        job = subjects[key][0]
        if why is not None or "error" in res:
            errors[(job.item, job.cls)] = why or res["error"]
            continue
        for m in res["measurements"]:
            m.evidence = keep(m.evidence)
            measurements.append(m)
        renders.update(keep(res["renders"]))
    return measurements, renders


__all__ = ["plan_jobs", "run_items"]
