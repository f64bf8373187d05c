"""The HTML report's compiled-template cache (readkit.report.html_report._TemplateCache, jinja2's
FileSystemBytecodeCache in readkit's cache folder): a second page needs no compile, a damaged or
unwritable cache only costs the compile, READKIT_NO_CACHE=1 turns it off."""
from __future__ import annotations

import jinja2
import pytest

from readkit.report import html_report


@pytest.fixture
def cache_root(tmp_path, monkeypatch):
    monkeypatch.setenv("READKIT_CACHE_DIR", str(tmp_path / "cache"))
    monkeypatch.delenv("READKIT_NO_CACHE", raising=False)
    return tmp_path / "cache"


def no_compiling(monkeypatch):
    def fail(self, *a, **k):
        raise AssertionError("compiled although cached")
    monkeypatch.setattr(jinja2.Environment, "compile", fail)


def test_a_second_environment_loads_the_compiled_template(cache_root, monkeypatch):
    first = html_report._environment().get_template(html_report.TEMPLATE)
    entries = list((cache_root / "templates").iterdir())
    assert len(entries) == 1
    no_compiling(monkeypatch)
    second = html_report._environment().get_template(html_report.TEMPLATE)
    assert second.name == first.name == html_report.TEMPLATE
    assert second.blocks.keys() == first.blocks.keys()


def test_a_damaged_entry_is_compiled_again(cache_root):
    html_report._environment().get_template(html_report.TEMPLATE)
    (entry,) = (cache_root / "templates").iterdir()
    entry.write_bytes(b"j2 damaged")
    assert html_report._environment().get_template(html_report.TEMPLATE).name == html_report.TEMPLATE
    entry.write_bytes(entry.read_bytes()[:40])             # cut short
    assert html_report._environment().get_template(html_report.TEMPLATE).name == html_report.TEMPLATE


def test_no_cache_when_switched_off_or_unwritable(tmp_path, monkeypatch):
    monkeypatch.setenv("READKIT_CACHE_DIR", str(tmp_path / "cache"))
    monkeypatch.setenv("READKIT_NO_CACHE", "1")
    assert html_report._environment().bytecode_cache is None
    html_report._environment().get_template(html_report.TEMPLATE)
    assert not (tmp_path / "cache").exists()
    blocker = tmp_path / "file"
    blocker.write_text("")
    monkeypatch.setenv("READKIT_CACHE_DIR", str(blocker))  # a file where the folder would be
    monkeypatch.delenv("READKIT_NO_CACHE")
    assert html_report._environment().bytecode_cache is None
    assert html_report._environment().get_template(html_report.TEMPLATE).name == html_report.TEMPLATE
