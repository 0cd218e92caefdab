"""The files a project is expected to have, consistent with the package's metadata."""

import configparser
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _metadata():
    cfg = configparser.ConfigParser()
    cfg.read(ROOT / "setup.cfg")
    return cfg["metadata"]


def test_license_file_is_the_license_setup_cfg_declares():
    assert _metadata()["license"] == "MIT"
    assert (ROOT / "LICENSE").read_text().startswith("MIT License\n")


def test_citation_names_this_version_and_the_paper_it_reproduces():
    text = (ROOT / "CITATION.cff").read_text()
    assert "cff-version: 1.2.0" in text
    assert f"version: {_metadata()['version']}\n" in text
    assert "license: MIT" in text
    # the paper the README cites, by its DOI
    doi = "10.1007/s40571-021-00439-5"
    assert f'doi: "{doi}"' in text and doi in (ROOT / "README.md").read_text()


def test_changelog_has_a_section_for_this_version():
    assert f"({_metadata()['version']})" in (ROOT / "CHANGELOG.md").read_text()
