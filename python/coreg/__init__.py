"""coreg: accuracy analysis and compensation of cooperating industrial robots, and point-cloud
registration, from Python.

Lengths are mm and angles deg at every interface (a cloud given in metres stays in metres);
transforms are 4x4 numpy arrays with target = T @ source. Every job returns a report whose
to_json() is the JSON the coreg command writes. Bad input raises coreg.InputError; data that
give no trustworthy result raise coreg.NoResultError (coreg.IllConditionedError when the fit's
own covariance does not determine it). Warnings go through Python's warnings module.
"""
from ._coreg import (  # noqa: F401
    AnalysisReport,
    ApplyReport,
    BaseReport,
    CircleReport,
    ComparisonReport,
    CompensationReport,
    CooperativeReport,
    IllConditionedError,
    InputError,
    KinematicsReport,
    NoResultError,
    PointSet,
    ReflectorReport,
    RegistrationReport,
    SimulationReport,
    ValidationReport,
    __version__,
    analyze,
    apply,
    calibrate_base,
    calibrate_cooperative,
    calibrate_kinematics,
    calibrate_reflector,
    compare,
    compensate,
    draw_maps,
    fit_circle,
    points,
    read_points,
    read_transform,
    register,
    simulate,
    validate,
    write_report,
    write_transform,
)
