"""Files: the result directory (:mod:`deploydyn.io.results_dir`, re-exported here: the writer
:func:`write_results` and the reader :func:`load_results`), the CCSDS attitude and orbit
ephemerides (:mod:`deploydyn.io.aem`, :mod:`deploydyn.io.oem`) and the CZML document for CesiumJS
(:mod:`deploydyn.io.czml`)."""

from __future__ import annotations

from .results_dir import (
    CSV_NAME,
    DATA_FORMATS,
    SUMMARY_NAME,
    OutputExistsError,
    ResultsError,
    check_data_format,
    check_output_dir,
    clean_stale_debris,
    is_result_dir,
    load_results,
    require_rows,
    skipped_outputs,
    summary_json,
    tmp_dir_for,
    write_csv,
    write_results,
    write_summary,
)

__all__ = [
    "CSV_NAME",
    "DATA_FORMATS",
    "SUMMARY_NAME",
    "OutputExistsError",
    "ResultsError",
    "check_data_format",
    "check_output_dir",
    "clean_stale_debris",
    "is_result_dir",
    "load_results",
    "require_rows",
    "skipped_outputs",
    "summary_json",
    "tmp_dir_for",
    "write_csv",
    "write_results",
    "write_summary",
]
