"""Parameter studies: sweeps, sensitivity analyses and virtual cohorts on Dask.

::

    from hemo_fmu.study import run_study
    table = run_study("scenarios/study_cca.toml", "results/study_cca", workers=2)
    table.column("mid.P_sys_mmHg")         # one value per sample
    table.sobol                            # Sobol' indices (Saltelli designs)

Modules: spec (study files), sampling (designs), apply (parameter changes on a
Model), base and runners (what a sample runs), features (last-cycle summaries),
execute (Dask), storage (resumable results), sobol (indices), plots; the
``hemo-fmu study`` command is hemo_fmu.cli.study.
"""
from .execute import StudyRunError, StudyTable, run_one, run_study
from .features import PROBE_FEATURES, feature_columns, foot_time, sample_features
from .runners import Runner, SampleOutput, ScenarioRunner, make_runner, probe_distance
from .sampling import Design, make_design, saltelli_matrices
from .sobol import sobol_indices, study_sobol_indices
from .spec import ParameterError, Study, StudyError, load_study, study_from_dict
from .storage import ResultStore, read_table, read_waveforms

__all__ = ["run_study", "run_one", "StudyTable", "StudyRunError", "load_study", "study_from_dict",
           "Study", "StudyError", "ParameterError", "make_design", "Design", "saltelli_matrices",
           "Runner", "ScenarioRunner", "SampleOutput", "make_runner", "probe_distance",
           "PROBE_FEATURES", "feature_columns", "foot_time", "sample_features", "sobol_indices",
           "study_sobol_indices", "ResultStore", "read_table",
           "read_waveforms"]
