"""The audit stage: plan the renders the checks need, render them, run each check once, build the report.

    plan.py      which renders (RenderPlan) the requested analyzers need, before any ray is cast
    render.py    the renders of a roster, turned into the analyzers' Inputs
    analyze.py   each check run once, graded with the thresholds that apply to each subject
    accuracy.py  the coarse second run that puts an accuracy on every number
    run.py       run_audit / run_image_audit: the whole pipeline, an AuditResult at the end
    result.py    AuditResult (the report document plus the pictures the HTML report shows)
    bench.py     accuracy against time over quality settings (`readkit bench`)
"""
from readkit.audit.run import NOT_FOR_IMAGES, is_image_manifest, run_audit, run_image_audit

__all__ = ["NOT_FOR_IMAGES", "is_image_manifest", "run_audit", "run_image_audit"]
