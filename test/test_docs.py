"""The documentation: the Sphinx site builds with warnings as errors (what ``make docs`` runs), every
page of the toctrees is in the output, the API reference documents the core's classes and functions,
and the README stays a short entry page (at most 200 lines) that names the CI's test command."""
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
DOCS = ROOT / "docs"
README_MAX_LINES = 200  # issue 20
# documented names of the core (module, name): each must appear as an autodoc entry on the API page
API_NAMES = [
    ("hydraulic_ros.model.parameters", "PlantParameters"),
    ("hydraulic_ros.model.parameters", "load_parameters"),
    ("hydraulic_ros.control.sliding_mode", "SlidingModeGains"),
    ("hydraulic_ros.sim.closed_loop", "simulate_closed_loop"),
    ("hydraulic_ros.recording.reader", "read_recording"),
    ("hydraulic_ros.diagnose.engine", "diagnose"),
    ("hydraulic_ros.diagnose.result", "Diagnosis"),
    ("hydraulic_ros.diagnose.result", "Verdict"),
    ("hydraulic_ros.diagnose.effects.base", "Effect"),
    ("hydraulic_ros.exceptions", "IntegrationError"),
]


def _toctree_pages() -> list[str]:
    """Every document named in a toctree of the site, as ``folder/page`` (recursively)."""
    pages, todo = [], ["index"]
    while todo:
        page = todo.pop()
        pages.append(page)
        text = (DOCS / f"{page}.md").read_text()
        base = os.path.dirname(page)
        for block in re.findall(r"```\{toctree\}\n(.*?)```", text, flags=re.S):
            for line in block.splitlines():
                line = line.strip()
                if line and not line.startswith(":"):
                    todo.append(os.path.normpath(os.path.join(base, line)))
    return pages


@pytest.fixture(scope="module")
def site(tmp_path_factory):
    out = tmp_path_factory.mktemp("docs_html")
    run = subprocess.run([sys.executable, "-m", "sphinx", "-W", "--keep-going", "-q", "-b", "html", str(DOCS),
                          str(out)], cwd=ROOT, capture_output=True, text=True)
    assert run.returncode == 0, "sphinx -W failed:\n" + run.stderr + run.stdout
    return out


def test_site_builds_with_warnings_as_errors_and_has_every_toctree_page(site):
    pages = _toctree_pages()
    assert len(pages) >= 20, pages  # the user guide, design, results, developer and API pages
    missing = [p for p in pages if not (site / f"{p}.html").is_file()]
    assert not missing, missing


def test_every_page_is_in_a_toctree():
    listed = set(_toctree_pages())
    sources = {str(p.relative_to(DOCS).with_suffix("")) for p in DOCS.rglob("*.md") if "_build" not in p.parts}
    assert sources - listed == set()


@pytest.mark.parametrize("module,name", API_NAMES)
def test_api_page_documents_the_core(site, module, name):
    html = (site / "api" / "index.html").read_text()
    assert f'id="{module}.{name}"' in html, f"{module}.{name} not documented on the API page"


def test_readme_is_short_and_names_the_ci_test_command():
    readme = (ROOT / "README.md").read_text()
    assert len(readme.splitlines()) <= README_MAX_LINES, len(readme.splitlines())
    ci = (ROOT / ".ci" / "run").read_text()
    assert "make test" in ci and "make test" in readme
    assert "make install" in readme and "make docs" in readme
