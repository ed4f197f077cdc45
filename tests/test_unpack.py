"""FMUs are unpacked once per distinct file: into the user's cache, kept between runs, or without one into a
temporary folder per process."""
from __future__ import annotations

import zipfile
from pathlib import Path

import pytest

from auv_cosim import fmi


@pytest.fixture
def fresh(monkeypatch):
    """As if in a new process: nothing unpacked yet."""
    monkeypatch.setattr(fmi, "_UNPACKED", {})
    monkeypatch.setattr(fmi, "_TEMPORARY", [])


def test_an_fmu_is_unpacked_into_the_cache_once_and_found_there_again(probe_fmu, tmp_path, monkeypatch, fresh):
    monkeypatch.setenv(fmi.CACHE_ENV, str(tmp_path / "cache"))
    folder = Path(fmi.unpack_once(probe_fmu))
    assert folder == tmp_path / "cache" / "fmus" / fmi.file_sha256(probe_fmu)
    assert (folder / "modelDescription.xml").is_file() and (folder / "binaries" / "linux64").is_dir()
    monkeypatch.setattr(fmi, "_UNPACKED", {})  # a later process
    monkeypatch.setattr(zipfile.ZipFile, "extractall", lambda *a, **k: pytest.fail("unpacked again"))
    assert Path(fmi.unpack_once(probe_fmu)) == folder
    assert fmi._TEMPORARY == []


def test_a_half_unpacked_folder_left_behind_is_not_taken(probe_fmu, tmp_path, monkeypatch, fresh):
    monkeypatch.setenv(fmi.CACHE_ENV, str(tmp_path / "cache"))
    key = fmi.file_sha256(probe_fmu)
    leftover = tmp_path / "cache" / "fmus" / f".{key[:12]}-killed"
    leftover.mkdir(parents=True)
    folder = Path(fmi.unpack_once(probe_fmu))
    assert folder.name == key and (folder / "modelDescription.xml").is_file()


def test_without_a_cache_each_process_unpacks_into_a_temporary_folder(probe_fmu, tmp_path, monkeypatch, fresh):
    monkeypatch.setenv(fmi.CACHE_ENV, "off")
    assert fmi.cache_folder() is None
    folder = fmi.unpack_once(probe_fmu)
    assert fmi._TEMPORARY == [folder] and fmi.unpack_once(probe_fmu) == folder


def test_an_unwritable_cache_falls_back_to_a_temporary_folder(probe_fmu, tmp_path, monkeypatch, fresh):
    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    monkeypatch.setenv(fmi.CACHE_ENV, str(blocker))
    folder = fmi.unpack_once(probe_fmu)
    assert fmi._TEMPORARY == [folder] and (Path(folder) / "modelDescription.xml").is_file()
