"""Studies: several learners x seeds at equal budgets, evaluated on the same suites, reported.

    from drivelab import study
    config = study.read_study("configs/studies/quick.yaml")
    jobs = study.run_study(config, "out/quick")          # resumes; never re-runs a finished run
    study.write_report(config, jobs, "out/quick")        # report.html, report.md

:mod:`.plan` reads the study file and orders its jobs, :mod:`.run` runs them (locally or
on Ray), :mod:`.stats` holds the few-runs statistics, :mod:`.report` writes the report.
"""

from .plan import Job, StudyConfig, only, plan, read_study
from .report import write_report
from .run import run_job, run_study

__all__ = ["Job", "StudyConfig", "only", "plan", "read_study", "run_job", "run_study", "write_report"]
