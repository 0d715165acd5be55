# Type stubs of coreg's C++ core. Lengths mm, angles deg; transforms 4x4 with target = T @ source.
from os import PathLike
from typing import Any, Optional, Sequence, Union

import numpy as np
import numpy.typing as npt

__version__: str

class InputError(ValueError): ...
class NoResultError(RuntimeError): ...
class IllConditionedError(NoResultError): ...

Array = npt.NDArray[np.float64]
Points = Union["PointSet", str, PathLike, Array]
Transform = Union[str, PathLike, Array]

class PointSet:
    @property
    def xyz(self) -> Array: ...  # (N, 3), mm
    @property
    def ids(self) -> list[str]: ...
    @property
    def source(self) -> str: ...
    @property
    def nonfinite_removed(self) -> int: ...
    @property
    def unit(self) -> str: ...  # 'mm', or '' for a PCD/PLY file read without a unit
    def __len__(self) -> int: ...

def read_points(path: str, columns: Optional[Sequence[str]] = ..., id_column: str = ...,
                unit: str = ..., drop_nonfinite: bool = ...) -> PointSet: ...
def points(xyz: Array, ids: Optional[Sequence[str]] = ...) -> PointSet: ...
def read_transform(path: str) -> Array: ...
def write_transform(path: str, T: Transform) -> None: ...

class CompensationReport:
    T_C: Array
    C: Array
    B_T_T_B_W_corrected: Array
    before: dict[str, Any]
    after: dict[str, Any]
    reduction: float
    termination: str
    text: str
    def to_json(self) -> dict[str, Any]: ...
    def write_json(self, path: str) -> None: ...
    def write_per_point(self, path: str) -> None: ...

def compensate(tool: Points, workpiece: Points, *, tool_base: Optional[Transform] = ...,
               workpiece_base: Optional[Transform] = ..., base: Optional[Transform] = ...,
               frame: str = ..., method: str = ..., reject: str = ..., robust: str = ...,
               robust_iterations: int = ..., pair_by: str = ...,
               allow_unpaired: bool = ..., max_scale_difference: float = ...,
               bootstrap: int = ..., seed: int = ..., folds: int = ..., fold_seed: int = ...,
               max_iterations: int = ..., max_correspondence_distance: float = ...,
               ransac_iterations: int = ..., max_rounds: int = ..., min_kept: float = ...,
               max_rotation_uncertainty: float = ..., max_translation_uncertainty: float = ...,
               allow_ill_conditioned: bool = ..., tool_sigma: Optional[Any] = ...,
               workpiece_sigma: Optional[Any] = ...,
               tracker_uncertainty: str = ...) -> CompensationReport: ...

class RegistrationReport:
    T_target_source: Array
    termination: str
    detail: str
    iterations: int
    fitness: float
    inlier_rmse: float
    inlier_fraction: float
    inliers: int
    distance: Array
    ill_conditioned: bool
    text: str
    def to_json(self) -> dict[str, Any]: ...
    def write_json(self, path: str) -> None: ...

def register(source: Points, target: Points, *, method: str = ...,
             initial: Optional[Transform] = ..., estimator: str = ..., pair_by: str = ...,
             max_iterations: int = ..., max_correspondence_distance: float = ...,
             translation_epsilon: float = ..., rotation_epsilon: float = ...,
             fitness_epsilon: float = ..., reciprocal: bool = ..., voxel: float = ...,
             reject: str = ..., threads: int = ..., min_kept: float = ...,
             max_rotation_uncertainty: float = ..., max_translation_uncertainty: float = ...,
             allow_ill_conditioned: bool = ..., refine: str = ..., feature_voxel: float = ...,
             normal_radius: float = ..., feature_radius: float = ..., match_ratio: float = ...,
             mutual: bool = ..., consensus_iterations: int = ...,
             consensus_confidence: float = ..., inlier_distance: float = ...,
             edge_similarity: float = ..., min_consensus: int = ...,
             refine_voxel: float = ..., seed: int = ...,
             min_surface_constraint: float = ..., ambiguity: float = ...,
             cross_check: bool = ...) -> RegistrationReport: ...

class KinematicsReport:
    parameters: list[dict[str, Any]]
    S_T_B: Array
    tool: list[float]
    text: str
    def to_json(self) -> dict[str, Any]: ...
    def robot_json(self) -> dict[str, Any]: ...
    def write_robot(self, path: str) -> None: ...

def calibrate_kinematics(robot: str, joints: Array, measured: Points, *,
                         tool_offset: Sequence[float] = ..., model: str = ...,
                         prior: Union[str, Sequence[float]] = ..., folds: int = ...,
                         groups: Optional[Sequence[int]] = ..., seed: int = ...,
                         compliance: bool = ..., redundancy_tolerance: float = ...,
                         max_iterations: int = ..., threads: int = ...) -> KinematicsReport: ...

class AnalysisReport:
    e: Array  # (N, 3) mm, frame B_T
    ids: list[str]
    stats: dict[str, Any]
    text: str
    def to_json(self) -> dict[str, Any]: ...

def analyze(tool: Points, workpiece: Points, *, tool_base: Optional[Transform] = ...,
            workpiece_base: Optional[Transform] = ..., base: Optional[Transform] = ...,
            frame: str = ..., pair_by: str = ..., allow_unpaired: bool = ...,
            max_scale_difference: float = ...) -> AnalysisReport: ...

class ValidationReport:
    text: str
    def to_json(self) -> dict[str, Any]: ...

def validate(robot: str, joints: Array, measured: Points, *, nominal: str = ..., refit: str = ...,
             tool_offset: Optional[Sequence[float]] = ...) -> ValidationReport: ...

class CooperativeReport:
    T_C: Array  # kinematic, frame B_W
    T_C_rigid: Array
    B_T_T_B_W: Array
    converged: bool
    text: str
    def to_json(self) -> dict[str, Any]: ...
    def write_cell(self, path: str) -> None: ...

def calibrate_cooperative(cell: str, plan: str, tool: str, workpiece: str, *, folds: int = ...,
                          seed: int = ..., method: str = ..., reject: str = ...,
                          allow_unpaired: bool = ..., redundancy_tolerance: float = ...,
                          max_iterations: int = ..., threads: int = ...) -> CooperativeReport: ...

def write_report(result: Union[CompensationReport, dict[str, Any], str], folder: str, *,
                 plan: Optional[str] = ..., title: str = ..., colormap: str = ...,
                 size: Sequence[float] = ..., dpi: float = ...) -> int: ...

class ComparisonReport:
    table: str
    methods: list[str]
    def to_json(self) -> dict[str, Any]: ...
    def write_csv(self, path: str) -> None: ...

def compare(source: Points, target: Points, *, problem: str = ..., methods: Sequence[str] = ...,
            truth: Optional[Transform] = ..., noise: float = ..., outliers: float = ...,
            seeds: int = ..., folds: int = ..., pair_by: str = ...,
            max_correspondence_distance: float = ..., max_iterations: int = ...,
            into: Optional[Transform] = ...) -> ComparisonReport: ...

class SimulationReport:
    files: dict[str, str]
    text: str
    def write(self, folder: str, *, overwrite: bool = ...) -> None: ...

def simulate(cell: str, plan: str, *, seed: int = ..., sweeps: bool = ...,
             compensation: Optional[str] = ..., allow_ill_conditioned: bool = ...,
             perfect_robots: bool = ..., tracker_noise: Optional[float] = ...,
             repeatability: Optional[float] = ..., outliers: Optional[float] = ...,
             plan_cell: Optional[str] = ...) -> SimulationReport: ...

class CircleReport:
    centre: Array  # mm
    normal: Array
    radius: float  # mm
    rms: float  # mm
    text: str
    def to_json(self) -> dict[str, Any]: ...

def fit_circle(points: Points) -> CircleReport: ...

class BaseReport:
    S_T_B: Array  # 4x4, mm
    ill_conditioned: bool
    text: str
    def to_json(self) -> dict[str, Any]: ...

def calibrate_base(a1: Points, a1_angles: Sequence[float], a2: Points, a2_angles: Sequence[float],
                   *, robot: str = ..., a1_during_a2: float = ...,
                   max_rotation_uncertainty: float = ..., max_translation_uncertainty: float = ...,
                   allow_ill_conditioned: bool = ...) -> BaseReport: ...

class ReflectorReport:
    offset: float  # mm
    text: str
    def to_json(self) -> dict[str, Any]: ...

def calibrate_reflector(points: Points, *, at: Sequence[float] = ..., joint: int = ...,
                        robot: str = ...) -> ReflectorReport: ...

def draw_maps(result: Union[CompensationReport, dict[str, Any], str], folder: str, *,
              views: str = ..., components: str = ..., colormap: str = ...,
              size: Sequence[float] = ..., dpi: float = ..., range: Optional[Sequence[float]] = ...,
              scale: float = ..., kind: str = ..., per_layer: bool = ...,
              layer_tolerance: float = ..., slice: float = ...) -> list[str]: ...

class ApplyReport:
    poses: Array
    ids: list[str]
    def write_csv(self, path: str) -> None: ...

def apply(compensation: Union[CompensationReport, str], poses: Union[str, PathLike, Array], *,
          id_column: str = ...,
          allow_ill_conditioned: bool = ...) -> ApplyReport: ...
