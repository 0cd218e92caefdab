"""A study: a file of cases, one run folder each, run on dask.distributed and tabulated.

* :mod:`.file` — the study file and its cases (:class:`Study`, :class:`Case`);
* :mod:`.case` — one case folder and its dask task;
* :mod:`.runner` — the runner (a LocalCluster or a scheduler), resumable;
* :mod:`.table` — the results table rebuilt from the case folders.
"""

from .file import Case, Study, StudyError, load_study, parse_study
from .case import adopt_case, case_state, code_revision, prepare_case, read_case, run_case
from .table import COLUMNS, collect, read_table, write_tables
from .runner import adopt_rows, open_study, plan, prepare_study, run_study, select_cases, start_client

__all__ = ["adopt_case", "adopt_rows", "Case", "case_state", "code_revision", "collect", "COLUMNS",
           "load_study", "open_study", "parse_study", "plan", "prepare_case", "prepare_study", "read_case", "read_table",
           "run_case", "run_study", "select_cases", "start_client", "Study", "StudyError",
           "write_tables"]
