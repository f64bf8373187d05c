"""Ctrl-C while the audit replaces its two files leaves both old files (never a new report.json
beside the previous run's index.html)."""
import os

from assets import ROSTER, run_cli, write_roster


def test_interrupt_between_json_and_html_keeps_both(tmp_path, capsys, monkeypatch):
    roster = write_roster(tmp_path)
    out = tmp_path / "out"
    assert run_cli(capsys, "audit", roster, "--out", out, "--only", "value_gradient", "--no-accuracy")[0] in (0, 1)
    before = {q.name: q.read_bytes() for q in out.iterdir()}

    real_replace, calls = os.replace, []

    def replace_then_interrupt(src, dst):
        calls.append(dst)
        if len(calls) == 2:              # between the two renames
            raise KeyboardInterrupt
        real_replace(src, dst)

    roster.write_text(ROSTER.replace('"#808080"', '"#A0A0A0"'))
    monkeypatch.setattr(os, "replace", replace_then_interrupt)
    code, _, err = run_cli(capsys, "audit", roster, "--out", out, "--only", "value_gradient", "--no-accuracy")
    monkeypatch.setattr(os, "replace", real_replace)
    assert code == 130 and "nothing was overwritten" in err
    after = {q.name: q.read_bytes() for q in out.iterdir() if not q.name.endswith(".tmp")}
    assert after == before
