#include "coreg/jobs/parameters.hpp"

#include <map>
#include <set>
#include <stdexcept>

namespace coreg {
namespace {

// Grouped by scope; a scope is a settings struct (cloud, estimation, rejection, posedness,
// pairing, bases, samples, style) or one job's own parameters.
const std::map<std::string, std::string>& table() {
  static const std::map<std::string, std::string> t = {
      {"format.columns",
       "three columns holding x,y,z: header names or 1-based indices, e.g. 'x,y,z' or '2,3,4' "
       "(default: the columns named x, y, z, or ending in _x, _y, _z; without a header 3 fields "
       "x,y,z or 4 fields id,x,y,z)"},
      {"format.id_column",
       "the column holding point ids: header name or 1-based index; 'none' reads no ids (default: "
       "a column named id, point, name or point_id; column 1 of a 4-field file without header)"},
      {"format.unit", "unit of the coordinates in the file: mm or m (converted to mm on reading)"},
      {"format.delimiter",
       "field delimiter: auto, comma, semicolon, tab or space (runs of blanks)"},
      {"format.decimal",
       "decimal separator: auto (a field with ',' and no '.' reads as decimal comma unless ',' "
       "delimits), point or comma"},
      {"format.header",
       "whether the first non-comment line is a header: auto (when none of its fields is a "
       "number), yes or no"},
      {"analyze.tool", "measured tool robot reflector positions (text, PCD, PLY)"},
      {"analyze.workpiece", "measured workpiece robot reflector positions"},
      {"analyze.measured", "one robot: measured positions p_a"},
      {"analyze.desired", "one robot: desired (commanded) positions p_d"},
      {"analyze.json",
       "write the statistics as JSON to this file ('-': stdout, the table goes to stderr)"},
      {"analyze.per_point",
       "write id,e_x,e_y,e_z,eps (mm) per pair to this CSV file ('-': stdout)"},
      {"apply.compensation", "the JSON written by coreg compensate {json}"},
      {"apply.poses",
       "the tool robot's target poses B_T_T_P: text with a header id,X,Y,Z,A,B,C (mm, deg) or 7 "
       "fields per row without header"},
      {"apply.output", "write the CSV to this file (default: stdout)"},
      {"apply.allow_ill_conditioned",
       "use a compensation that compensate marked ill-conditioned (its data did not determine "
       "T_C)"},
      {"apply.id_column", "the id column of {poses}: header name or 1-based index (default: id)"},
      {"apply.delimiter", "field delimiter of {poses}: auto, comma, semicolon, tab or space"},
      {"apply.decimal", "decimal separator of {poses}: auto, point or comma"},
      {"calibrate_base.robot", "robot description file or preset"},
      {"calibrate_base.a1", "the A1 sweep"},
      {"calibrate_base.a2", "the A2 sweep"},
      {"calibrate_base.a1_during_a2", "A1 (deg) while A2 was swept"},
      {"calibrate_base.output", "S_T_B JSON (coreg transform form with the fit)"},
      {"calibrate_base.angle_column",
       "the column of the swept joint's angle (deg): header name or 1-based index"},
      {"reflector.sweep", "the sweep (x, y, z; angles optional)"},
      {"reflector.robot", "robot description file or preset"},
      {"reflector.joint", "the swept joint (1-based)"},
      {"reflector.at", "the configuration A1..A6 (deg) of the sweep, the swept joint at 0"},
      {"reflector.output", "JSON with radius_mm, offset_mm and the fit"},
      {"circle.points", "the points (text, PCD, PLY; mm)"},
      {"circle.output", "JSON with the circle ('-': stdout)"},
      {"pair.tool", "S_T_B_T (transform file)"},
      {"pair.workpiece", "S_T_B_W (transform file)"},
      {"pair.output", "B_T_T_B_W JSON"},
      {"cell.tool_base", "S_T_B_T of calibrate base"},
      {"cell.workpiece_base", "S_T_B_W of calibrate base"},
      {"cell.tool_reflector", "JSON of calibrate reflector"},
      {"cell.workpiece_reflector", "JSON of calibrate reflector"},
      {"cell.output", "the cell file to write"},
      {"cooperative_validation.cell",
       "a cell file of calibrate cooperative {output} (its models, bases and reflector offsets)"},
      {"cooperative_validation.nominal_cell",
       "the cell whose nominal models the calibrated ones are compared with"},
      {"cooperative_validation.plan", "the plan the robots were measured along (its joints)"},
      {"cooperative_validation.tool",
       "the tool robot's measured reflector positions (id,x,y,z, S)"},
      {"cooperative_validation.workpiece", "the workpiece robot's, likewise"},
      {"cooperative.plan", "the plan CSV the robots were measured along (its joints)"},
      {"cooperative.allow_unpaired",
       "leave out (and list) the plan's points that either file did not measure instead of "
       "stopping with an error"},
      {"cooperative.tool", "the tool robot's measured reflector positions, id,x,y,z (frame S, mm)"},
      {"cooperative.workpiece",
       "the workpiece robot's measured reflector positions, id,x,y,z (frame S, mm)"},
      {"cooperative.folds",
       "k-fold cross-validation by grid point (0: none): held-out e' of both the rigid T_C and the "
       "calibrated models, and each robot's held-out residuals"},
      {"cooperative.seed", "seed of the fold shuffle"},
      {"cooperative.redundancy_tolerance",
       "a parameter whose Jacobian column lies within this share of the span of those kept before "
       "it is fixed as redundant"},
      {"cooperative.lm_iterations",
       "iteration cap of each robot's Levenberg-Marquardt fit ({max_iterations} is the rigid "
       "method's)"},
      {"cooperative.threads",
       "folds fitted at a time (0: the machine's cores; results do not depend on it)"},
      {"cooperative.json",
       "every figure: both calibrations (parameters, residuals, held_out), T_C, the relative "
       "errors (mm); '-': stdout (the tables go to stderr)"},
      {"cooperative.corrected_plan",
       "write the plan's points with joint values from the calibrated models (IK nearest the "
       "plan's joints), for coreg program and simulate {plan_cell}"},
      {"cooperative.output", "the calibrated cell (JSON)"},
      {"samples.joints", "table of joint values, one row a sample"},
      {"samples.joint_columns",
       "the six columns A1..A6 of {joints} (header names or 1-based indices)"},
      {"samples.joint_unit", "unit of the joint values: deg or rad"},
      {"samples.measured", "the measured points (tracker frame; may be the {joints} file)"},
      {"samples.measured_columns", "x, y, z columns of {measured}"},
      {"samples.measured_unit", "unit of {measured}: mm or m"},
      {"samples.id_column",
       "pair joint rows and measured points by this column of both files (default: by order)"},
      {"samples.allow_unpaired",
       "with {id_column}: leave out (and list) joint rows whose id is not measured instead of "
       "stopping with an error"},
      {"validate.robot",
       "the robot model: a file of calibrate kinematics {output} (its calibration section gives "
       "its base, point offset and nominal model), another robot file, or a preset"},
      {"validate.nominal",
       "the nominal model to compare with (default: the one the file was calibrated from; a preset "
       "is its own)"},
      {"validate.refit",
       "none (the model's own base and point offset: the same tracker set-up), base (the tracker "
       "base refit, the model's point offset kept; a model without one has both refit) or "
       "base+offset"},
      {"validate.tool_offset",
       "the point offset x,y,z (mm, flange frame) to use instead of the model's"},
      {"validate.json", "write the statistics as JSON ('-': stdout)"},
      {"validate.per_point",
       "write per sample its error and the nominal model's (mm) as CSV ('-': stdout)"},
      {"kinematics.robot", "nominal robot description file or preset"},
      {"kinematics.model",
       "the parameters freed, nested: base (base and offset only), offsets (and the joints' zero "
       "offsets), lengths (and a, d), full (every DH parameter), or auto (the one of these with "
       "the lowest held-out error; needs {folds})"},
      {"kinematics.prior",
       "how far the parameters may plausibly deviate from the nominal robot, as a regularising "
       "term (MAP): default (lengths 1 mm, angles 0.1 deg, joint zero offsets 0.1 deg, the point "
       "offset 25 mm from {tool_offset}), LENGTH_MM,ANGLE_DEG,OFFSET_DEG,TOOL_MM, or none (plain "
       "least squares)"},
      {"kinematics.tool_offset", "start of the flange -> point offset x,y,z (mm, flange frame)"},
      {"kinematics.compliance",
       "also identify joint compliance under gravity (base z up): per joint, a yield (deg per m) "
       "of the measured point's lever and of the next axis's (a payload, the link's own mass); not "
       "part of the written robot, reported in the calibration"},
      {"kinematics.temperature_column",
       "a column of {joints} with each sample's temperature (any unit, e.g. deg C): also identify "
       "a thermal drift of the point (mm per unit) and a thermal scale of the arm (ppm per unit), "
       "linear in the departure from the mean"},
      {"kinematics.folds",
       "k-fold cross-validation (0: none): held-out errors of the base + offset fit and of the "
       "full one"},
      {"kinematics.fold_by",
       "columns of {joints} whose equal values keep rows in one fold (for instance the commanded "
       "position); default: each row on its own"},
      {"kinematics.seed", "seed of the fold shuffle"},
      {"kinematics.redundancy_tolerance",
       "a parameter whose Jacobian column lies within this share of the span of those kept before "
       "it is fixed as redundant"},
      {"kinematics.max_iterations", "Levenberg-Marquardt iteration cap"},
      {"kinematics.threads",
       "folds fitted at a time (0: the machine's cores; results do not depend on it)"},
      {"kinematics.json", "the calibration section alone (parameters, residuals in mm, held_out)"},
      {"kinematics.output", "the calibrated robot description (JSON)"},
      {"cloud.max_iterations",
       "iteration cap (PCL's setMaximumIterations); a run that reaches it is reported as "
       "max_iterations, not as converged"},
      {"cloud.max_correspondence_distance",
       "source points farther than this (mm) from their nearest target point are not "
       "correspondences, and not inliers in the fitness (PCL's setMaxCorrespondenceDistance; "
       "default: no limit, which lets far points pull)"},
      {"cloud.translation_epsilon",
       "converged when the last step moved the points by at most this (mm) and turned them by at "
       "most {rotation_epsilon} (0: PCL's default, 1e-3 mm for the icp family and ndt, 1e-6 mm a "
       "transform entry for gicp)"},
      {"cloud.rotation_epsilon",
       "the largest turn of a converged last step (deg; 0: 0.0081 deg for the icp family, none for "
       "ndt, 1e-6 a rotation entry for gicp). The icp family also stops when the mean squared "
       "error changes by less than 1e-12 mm^2 (PCL's absolute MSE criterion)"},
      {"cloud.fitness_epsilon",
       "PCL's setEuclideanFitnessEpsilon (icp family): converged when the mean squared error "
       "changes by less than this share of itself (0: not used)"},
      {"cloud.reciprocal",
       "icp family: only mutual nearest neighbours are correspondences (PCL's "
       "setUseReciprocalCorrespondences)"},
      {"cloud.voxel",
       "thin both clouds with PCL's VoxelGrid of this leaf size (mm) before registering; fitness, "
       "distances and the registered cloud use every point (0: no thinning)"},
      {"cloud.normal_neighbours",
       "point-to-plane: neighbours per normal (PCL's NormalEstimationOMP, k search) where a file "
       "has no normals or {voxel} moved the points"},
      {"cloud.gicp_neighbours",
       "gicp: neighbours per local covariance (PCL's setCorrespondenceRandomness)"},
      {"cloud.ndt_resolution",
       "ndt: voxel size of the target's Gaussians (mm; 0: a tenth of the target's bounding-box "
       "diagonal)"},
      {"cloud.ndt_step_size",
       "ndt: largest Newton step of the More-Thuente line search (mm; 0: the resolution)"},
      {"cloud.ndt_outlier_ratio",
       "ndt: share of the points taken to be outliers in the score (PCL's setOulierRatio)"},
      {"cloud.reject",
       "correspondence rejection through PCL's rejectors: icp, icp-nl and point-to-plane in each "
       "iteration; pairs in fit-reject rounds (at most 20) as coreg compensate: none; "
       "distance:<mm> (CorrespondenceRejectorDistance); median:<factor> (above factor x the median "
       "distance, CorrespondenceRejectorMedianDistance); ransac:<mm> (outside the RANSAC "
       "consensus, CorrespondenceRejectorSampleConsensus); trimmed:<ratio> (keep the closest "
       "ratio, CorrespondenceRejectorTrimmed)"},
      {"cloud.robust",
       "a robust kernel instead of --reject, as {robust} of coreg compensate: pairs take every "
       "kernel (huber:<K>, cauchy:<K>, geman-mcclure:<K>, tukey:<K>, gnc, gnc:<K>; K in mm); icp "
       "weighs each correspondence by its distance under huber, cauchy, geman-mcclure or tukey"},
      {"cloud.robust_iterations", "pairs --robust: cap on weighted fits (gnc: all its stages)"},
      {"cloud.ransac_iterations", "ransac: random 3-point samples per rejection"},
      {"cloud.min_inlier_fraction",
       "flag (warning, 'low_overlap' in the JSON) a result with fewer source points within the "
       "maximum correspondence distance than this share"},
      {"cloud.threads",
       "threads for the nearest-neighbour queries and normal estimation (0: every core; the result "
       "does not depend on it)"},
      {"global.feature_voxel",
       "global: voxel-grid leaf (mm) of the thinned copies the FPFH features are computed on; the "
       "radii below are multiples of it (0: the larger of 1/50 of the smaller cloud's "
       "bounding-box diagonal and twice its point spacing)"},
      {"global.normal_radius",
       "global: the features' normals from the neighbours within this many voxels (PCL's "
       "NormalEstimationOMP, radius search)"},
      {"global.feature_radius",
       "global: each FPFH histogram over the neighbours within this many voxels (PCL's "
       "FPFHEstimationOMP)"},
      {"global.match_ratio",
       "global: keep a source feature's nearest target feature when it is nearer than this share "
       "of the second nearest (Lowe's ratio test; 1: keep every nearest)"},
      {"global.mutual",
       "global: keep only matches that are each other's nearest feature both ways"},
      {"global.consensus_iterations",
       "global: RANSAC hypotheses (3 matches each) at most; a run that reaches it before "
       "{consensus_confidence} says max_iterations"},
      {"global.consensus_confidence",
       "global: stop drawing when a better consensus is this unlikely to have been missed (from "
       "the best's inlier share)"},
      {"global.inlier_distance",
       "global: a match within this many voxels under a hypothesis supports it; also the "
       "refinement's {max_correspondence_distance} unless that is given"},
      {"global.edge_similarity",
       "global: try a 3-match sample only when every edge in one cloud is at least this share of "
       "the same edge in the other (a rigid motion keeps lengths)"},
      {"global.min_consensus",
       "global: fewer matches supporting the best hypothesis than this is no consensus: no "
       "transform (exit 3)"},
      {"global.seed",
       "global: seed of the RANSAC's draws (the result does not depend on {threads})"},
      {"global.refine_voxel",
       "global: the refinement runs on copies thinned to this many voxels (0: every point; "
       "point-to-plane's normals need neighbourhoods wider than the noise); its fitness and "
       "distances use every point"},
      {"global.ambiguity",
       "global: the best hypothesis distinct from the winner is refined too; when it lands "
       "elsewhere with at least this share of the winner's overlap, the data hold two answers: "
       "ambiguous, no result (exit 3)"},
      {"global.no_cross_check",
       "global: do not register the target onto the source as well (from the same features); by "
       "default a result the other way does not land on (within the refinement's voxel) is "
       "refused (exit 3): a wrong answer found by chance does not repeat"},
      {"global.refine",
       "global: the refinement on every point from the consensus: point-to-plane or icp (the "
       "icp family's flags apply to it)"},
      {"pairing.pair_by",
       "how points of the two files are paired: id (the same point id in both files) or order (row "
       "i with row i; only when the files have no ids)"},
      {"pairing.allow_unpaired",
       "skip ids that are in one file only (they are listed in the result) instead of stopping "
       "with an error"},
      {"pairing.max_scale_difference",
       "the paired sets must have one scale: a similarity fit's scale beyond 1 +- this share stops "
       "with exit 2 (the files' units differ, or the points are paired wrongly)"},
      {"bases.frame",
       "frame of the measured positions: S (laser tracker) or B_T (already in the tool robot's "
       "base frame)"},
      {"bases.tool_base", "S_T_B_T: the tool robot's base in the tracker frame"},
      {"bases.workpiece_base",
       "S_T_B_W: the workpiece robot's base in the tracker frame (with {tool_base}, Eq. 7 gives "
       "B_T_T_B_W)"},
      {"bases.base", "B_T_T_B_W: the workpiece robot's base in the tool robot's base frame"},
      {"estimation.method",
       "how the rigid transform is estimated from the pairs: kabsch (coreg's closed form: the "
       "pairs' moments in one pass in double precision, then the 3x3 SVD; the same least-squares "
       "minimiser as svd at a fraction of its time and memory), or through PCL: svd "
       "(TransformationEstimationSVD, closed form), dq (TransformationEstimationDualQuaternion, "
       "closed form), lm (TransformationEstimationLM, Levenberg-Marquardt, local, >= 6 pairs), icp "
       "(IterativeClosestPoint: nearest-neighbour correspondences, ids not used, as in the paper)"},
      {"estimation.reject",
       "outlier rejection through PCL's rejectors: none; distance:<mm> (residual above the "
       "threshold, CorrespondenceRejectorDistance); median:<factor> (residual above factor x the "
       "median residual, CorrespondenceRejectorMedianDistance); ransac:<mm> (outside the RANSAC "
       "consensus with this inlier threshold, CorrespondenceRejectorSampleConsensus); "
       "trimmed:<ratio> (keep the best ratio of pairs, CorrespondenceRejectorTrimmed). distance, "
       "median and trimmed fit, reject and refit until the rejected set is stable"},
      {"estimation.robust",
       "a robust kernel instead of --reject: every pair weighed by its residual r, refitted by "
       "weighted kabsch until stable (iteratively reweighted least squares, from the "
       "least-squares fit): none; huber:<K> (weight 1 up to K mm, K/r above); cauchy:<K> "
       "(1/(1+(r/K)^2)); geman-mcclure:<K> (1/(1+(r/K)^2)^2); tukey:<K> ((1-(r/K)^2)^2, 0 beyond "
       "K); gnc or gnc:<K> (truncated least squares at K by graduated non-convexity, which needs "
       "no initial guess; without K, K is found in the data: 4.03 robust standard deviations of "
       "the pairs kept). A pair whose weight ends below 0.01 counts as rejected"},
      {"estimation.robust_iterations", "--robust: cap on weighted fits (gnc: all its stages)"},
      {"estimation.max_iterations", "icp: iteration cap"},
      {"estimation.max_correspondence_distance",
       "icp: nearest neighbours farther than this (mm) are not correspondences (default: no "
       "limit)"},
      {"estimation.translation_epsilon",
       "icp: converged when an iteration moves the points by less than this (mm) ..."},
      {"estimation.rotation_epsilon", "icp: ... and turns them by less than this (deg)"},
      {"estimation.ransac_iterations", "ransac: number of random 3-pair samples"},
      {"estimation.max_rounds", "distance, median, trimmed: cap on fit-reject rounds"},
      {"rejection.min_kept",
       "the floor under rejection: a rejector that keeps fewer than this share of the pairs (or "
       "fewer than the estimator needs: 3, lm 6) gives no result (exit 3)"},
      {"posedness.max_rotation_uncertainty",
       "the largest standard uncertainty (1 sigma, deg) of the fitted rotation about its "
       "worst-determined axis, from the fit's covariance; beyond it the fit is ill-conditioned: no "
       "result (exit 3)"},
      {"posedness.max_translation_uncertainty",
       "the largest standard uncertainty (1 sigma, mm) of the fitted translation at the points' "
       "centroid (default: 1 % of the points' RMS extent along their principal axis)"},
      {"cloud.min_surface_constraint",
       "cloud methods: a motion that moves the overlapping source points off the target's surface "
       "by less than this share of its size (RMS) is not fixed by the shapes (a sphere's turns, a "
       "cylinder's turn about its axis, a plane's slides): ill-conditioned, no result (exit 3)"},
      {"posedness.allow_ill_conditioned",
       "give an ill-conditioned fit anyway: a warning on stderr and \"ill_conditioned\": true in "
       "the JSON; apply and simulate refuse such a compensation unless given this flag too"},
      {"compare.noise",
       "add Gaussian noise of this standard deviation (mm, per axis) to the target points, drawn "
       "anew for each seed"},
      {"compare.outliers",
       "move this share of the target points (0 to 1) by a random direction and a distance from "
       "{outlier_distance}, drawn anew for each seed"},
      {"compare.outlier_distance",
       "LO:HI, how far outliers move (mm; default: 2 % to 10 % of the target's bounding-box "
       "diagonal)"},
      {"compare.initial_error",
       "DEG,MM: clouds start from the truth (or {initial}) turned by DEG about a random axis "
       "through the moved source's centroid and shifted by MM in a random direction"},
      {"compare.seeds",
       "run seeds 1..N of the perturbation (at most 1000: every row is kept for the table and the "
       "chart)"},
      {"compare.problem",
       "pairs (SOURCE and TARGET paired by id or order), clouds (no pairing), or auto (pairs when "
       "both files have ids)"},
      {"compare.methods",
       "comma-separated METHOD[+REJECTION|+KERNEL] list. Pairs: kabsch, svd, dq, lm, icp "
       "(default: svd,dq,lm,icp,svd+median:3,svd+trimmed:0.9). Clouds: icp, icp-nl, "
       "point-to-plane, gicp, ndt (default: all five and icp+median:3). REJECTION as {reject} of "
       "coreg register: distance:<mm>, median:<factor>, ransac:<mm>, trimmed:<ratio>; KERNEL as "
       "{robust}: kabsch+huber:<K>, +cauchy:<K>, +geman-mcclure:<K>, +tukey:<K>, +gnc, +gnc:<K>; "
       "icp+ the four with K"},
      {"compare.truth",
       "the true T_target_source (transform file), for the rotation error (angle of R R_true^T, "
       "deg) and the translation error (|t - t_true|, at the source frame's origin, mm)"},
      {"compare.truth_key",
       "the key of the truth in a JSON file holding several transforms, e.g. C_ideal_B_T in coreg "
       "simulate's truth.json"},
      {"compare.into",
       "a transform F (e.g. S_T_B_T, the tool robot's base): both files are mapped by inverse(F) "
       "first, so that the estimate is in F's frame (as coreg compensate fits C in B_T)"},
      {"compare.initial", "clouds: the initial guess of T_target_source (default: identity)"},
      {"compare.folds",
       "pairs: k of the k-fold cross-validation (seeded split; held-out residuals)"},
      {"compare.csv", "write one row per method x seed as CSV ('-': stdout)"},
      {"compare.json", "write the rows and the perturbation as JSON ('-': stdout)"},
      {"compare.chart",
       "draw box plots per method as PNG: held-out residuals (pairs) or inlier distances (clouds) "
       "over every seed, and the errors against the truth"},
      {"compensate.tool", "measured tool robot reflector positions (text, PCD, PLY)"},
      {"compensate.workpiece", "measured workpiece robot reflector positions"},
      {"compensate.json",
       "write the result (T_C, B_T_T_B_W_corrected, before, after, rejected, ...) as JSON to this "
       "file ('-': stdout, the tables go to stderr)"},
      {"compensate.no_json_points",
       "leave the per-pair array (\"points\") out of {json}: about 360 bytes a pair, 360 MB for a "
       "million; map and report need it (or read {per_point})"},
      {"compensate.per_point",
       "write per pair: id, e before, e after (mm) and inlier (1/0) as CSV ('-': stdout)"},
      {"compensate.bootstrap",
       "resamples of the inlier pairs for T_C's 95 % bootstrap intervals (0: none; the covariance "
       "from the fit is always given)"},
      {"compensate.seed", "seed of the bootstrap resampling"},
      {"compensate.folds",
       "k-fold cross-validation (0: none; at least 2; more than the pairs: one a pair): the Table "
       "2 statistics of every pair predicted by a C fitted without its fold, beside those on the "
       "fitting points"},
      {"compensate.fold_seed", "seed of the fold shuffle"},
      {"compensate.sigma_columns",
       "X,Y,Z: the columns (header names or 1-based indices) of each point's standard "
       "uncertainty per axis, in both files, in the coordinates' unit (e.g. std_x,std_y,std_z): "
       "the fit minimises the pairs' Mahalanobis distances, and T_C's covariance, bootstrap and "
       "held-out figures use them"},
      {"compensate.tracker_uncertainty",
       "R,A: the laser tracker's standard uncertainty, R mm along its line of sight and A "
       "micro-radians (um per m) across it, the tracker at the origin of S: each point gets the "
       "anisotropic covariance of its distance and direction, and the fit is weighted as with "
       "{sigma_columns}"},
      {"style.size", "figure size WxH (inches), e.g. 8x6"},
      {"style.dpi", "pixels per inch; text and lines scale with it"},
      {"style.colormap", "heat map: viridis, turbo, plasma or jet"},
      {"style.range", "LO:HI: the colour scale (mm), e.g. 0:2 (default: 0 to the largest value)"},
      {"maps.range",
       "LO:HI: the colour scale of every accuracy map (mm), e.g. 0:8 (default: 0 to the largest "
       "value, shared by the before and after maps)"},
      {"maps.scale",
       "drawn line length per mm of deviation (default: a round factor that draws the largest "
       "deviation about 1/12 of the workspace)"},
      {"grid.output", "the plan CSV to write (required unless {print_cell})"},
      {"grid.margin",
       "joint-limit margin (deg): every joint of a kept point stays this far inside its limits "
       "(default: the cell's joint_margin_deg, 0 for the presets)"},
      {"grid.step", "grid step (mm), replacing the cell's box.step_mm"},
      {"grid.print_cell",
       "print the cell as JSON (a preset written out in full, to start a cell file from) and exit"},
      {"map.compensation", "the JSON of coreg compensate {json}"},
      {"map.analysis", "the JSON of coreg analyze {json} (two robots): before compensation only"},
      {"map.view", "xy, xz, yz (orthographic, frame B_T), 3d (oblique), a comma list, or all"},
      {"map.component",
       "x, y, z, eps, a comma list, or all (views that cannot show a component's lines are "
       "skipped)"},
      {"map.output",
       "the folder for the PNG files, built whole and swapped in (earlier maps in it go, other "
       "files stay)"},
      {"map.kind",
       "lines (Figure 8: a line at each point) or field (a heat map of each z layer: the "
       "deviations interpolated linearly between its points, with contours; "
       "field_<component>_layer<k>_z<z>_<before|after|after_own-range>.png, and every layer on "
       "one page: field_<component>_overview_<before|after>.png)"},
      {"map.per_layer",
       "lines: one map a z layer in each view (map_<component>_<view>_layer<k>_z<z>_<before|"
       "after>.png, one colour range and line scale for all), so that the xy view shows each "
       "layer unhidden"},
      {"map.layer_tolerance",
       "field and {per_layer}: points whose z lie within this of the layer's last (mm) are one "
       "layer"},
      {"map.slice",
       "field and {per_layer}: slices of this thickness (mm) in z instead of layers, for points "
       "not on a grid (0: layers)"},
      {"program.plan", "the plan CSV written by coreg grid"},
      {"program.robot", "which robot's program: tool or workpiece"},
      {"program.format", "krl (NAME.src + NAME.dat) or csv (NAME.csv)"},
      {"program.output", "the folder to write into (created if missing)"},
      {"program.name",
       "program name: a KRL name, at most 24 characters (default: coreg_tool or coreg_workpiece)"},
      {"program.wait", "wait after every motion (s), for the tracker to measure"},
      {"program.velocity", "axis velocity $VEL_AXIS (% of each axis' maximum speed)"},
      {"register.method",
       "icp (IterativeClosestPoint, point to point), icp-nl (IterativeClosestPointNonLinear, "
       "Levenberg-Marquardt), point-to-plane (IterativeClosestPointWithNormals; normals from the "
       "files or estimated), gicp (GeneralizedIterativeClosestPoint), ndt "
       "(NormalDistributionsTransform), pairs (known correspondences by id or order: {estimator}); "
       "global (no initial guess: FPFH features matched, a RANSAC over the matches, then "
       "{refine} on every point)"},
      {"register.initial",
       "initial guess of T_target_source: coreg transform JSON or a 4x4 text matrix (translation "
       "in mm; default: identity)"},
      {"register.estimator",
       "pairs: kabsch (coreg's one-pass closed form), svd (TransformationEstimationSVD), dq (dual "
       "quaternion) or lm (Levenberg-Marquardt)"},
      {"register.json",
       "write T_target_source (matrix, translation_mm, rotation_deg, kuka_xyzabc), the parameters "
       "and the summary as JSON ('-': stdout)"},
      {"register.matrix",
       "write the 4x4 matrix (row-major text, translation in mm) to this file instead of stdout "
       "('-': stdout)"},
      {"register.output",
       "write the registered source (every point moved by T, normals turned) in the source's unit; "
       "format by {output_format}, else the name's ending .pcd, .ply, .csv, else the source's "
       "format (PCD and PLY: binary doubles)"},
      {"register.output_format", "format of {output}: pcd, ply or csv"},
      {"register.distances",
       "write per source point (pairs: per pair) id, the moved position (mm), its distance to the "
       "nearest target point (pairs: to its partner; mm) and inlier 1/0 as CSV ('-': stdout; the "
       "matrix then needs {matrix})"},
      {"register.map", "draw the moved source coloured by its distance to the target as PNG"},
      {"register.view", "view of {map}: xy, xz, yz or 3d (oblique)"},
      {"report.compensation", "the JSON of coreg compensate {json}"},
      {"report.plan", "the plan CSV of coreg grid, for the measurement path figure"},
      {"report.output",
       "the report folder, built whole and swapped in (an earlier report in it goes, other files "
       "stay)"},
      {"report.title", "the page title"},
      {"setup.cell",
       "the measurement cell: a cell file (JSON, see docs/cli.md) or a preset name (paper)"},
      {"program.cell",
       "the measurement cell: a cell file (JSON, see docs/cli.md) or a preset name (paper); when "
       "given, the plan is checked against it (joint limits, and the joints reaching the plan's "
       "points to 0.01 mm)"},
      {"simulate.plan", "the plan CSV written by coreg grid for this cell"},
      {"simulate.output", "the folder to write into (created if missing)"},
      {"simulate.seed", "seed of every random draw (robot errors, noise, outliers)"},
      {"simulate.compensation",
       "closed loop: the JSON of coreg compensate {json} for this cell; measures again with the "
       "workpiece robot driven by Eq. 6 and writes tool_compensated.csv, workpiece_compensated.csv "
       "and closed_loop.json (predicted and measured residuals)"},
      {"simulate.allow_ill_conditioned",
       "closed loop: use a compensation that compensate marked ill-conditioned"},
      {"simulate.overwrite",
       "replace the files of an earlier measurement in {output} that differ from this one's, "
       "and remove those of an earlier run that this one does not write (closed loop, sweeps; "
       "without it a differing file stops the run before anything is written)"},
      {"simulate.tracker_noise",
       "tracker noise, per-axis standard deviation (mm), replacing the cell's"},
      {"simulate.repeatability",
       "both robots' repeatability RP (ISO 9283, mm), replacing the cell's"},
      {"simulate.outliers",
       "fraction of points (0..0.5) with a gross error of 3 to 10 mm (outlier_min_mm, "
       "outlier_max_mm) on one of the two measurements, replacing the cell's"},
      {"simulate.perfect_robots",
       "robots exactly as their nominal models (no DH, compliance or reflector errors); T_C, "
       "repeatability, noise and outliers stay"},
      {"simulate.sweeps",
       "also measure the calibration sweeps of both robots into DIR/sweeps: <robot>_a1.csv (a "
       "reflector on link 1, A1 -120..120 deg), _a2.csv (on link 2, A2 -150..-30 deg, A1 at 0), "
       "_a5.csv (the flange reflector, A5 -90..90 deg), every 2 deg at HOME, id,x,y,z,angle_deg; "
       "and sweeps/truth.json"},
      {"simulate.plan_cell",
       "the cell the plan was made with, as the controllers believe it (e.g. from coreg calibrate "
       "cell); {cell} stays the truth measured (default: {cell})"},
      {"simulate.true_compensation",
       "a transform file with the true T_C (frame B_W), replacing the cell's"},
  };
  return t;
}

// What each job does, keyed by its command ("register", "calibrate kinematics").
const std::map<std::string, std::string>& jobs() {
  static const std::map<std::string, std::string> t = {
      {"analyze",
       "Deviations between paired measurements and their statistics (paper Table 1).\nTwo robots "
       "(Eq. 3, 4): {tool} T {workpiece} W, e = p_T - p_W in the tool robot's base frame.\nOne "
       "robot (Eq. 1, 2): {measured} M {desired} D; the desired points are fitted rigidly into the "
       "measuring frame and e = p_a - p_d."},
      {"apply",
       "Eq. 6: the workpiece robot's target poses B_W_T_P = inverse(B_T_T'_B_W) * B_T_T_P for "
       "the\ntool robot's target poses, with the corrected base transform of a compensation. "
       "Output: CSV\nid,X,Y,Z,A,B,C (mm, deg; KUKA: R = Rz(A) Ry(B) Rx(C)), ids kept."},
      {"calibrate",
       "Calibrations by circle fits (paper sections 3.1, 4.2): a robot's base frame from its "
       "A1\nand A2 circles, a reflector's offset from a wrist sweep, the base-to-base "
       "transform\n(Eq. 7), and a cell with the calibrated values; and a robot's kinematic "
       "calibration\n(section 2.4) from tracker measurements. Sweep files: any point file (the "
       "format flags\nof every command) with x, y, z (tracker frame S) and the swept joint's angle "
       "(deg,\n--angle-column, default angle_deg)."},
      {"calibrate base",
       "S_T_B from an A1 sweep (a reflector on link 1) and an A2 sweep (on link 2)"},
      {"calibrate reflector",
       "the flange -> reflector z offset from a wrist pitch sweep: radius minus the model's "
       "axis-to-flange distance"},
      {"calibrate circle",
       "a 3-D circle fitted to any point file: centre, normal, radius, uncertainties"},
      {"calibrate pair", "Eq. 7: B_T_T_B_W = inverse(S_T_B_T) * S_T_B_W"},
      {"calibrate cell",
       "a cell file with calibrated bases and reflector offsets, for coreg grid and simulate "
       "{plan_cell} (its simulation section is dropped)"},
      {"calibrate cooperative",
       "both robots of a cell calibrated from the paired grid measurements (each robot's "
       "plan\njoints and its measured reflector): base pose, reflector offset and "
       "geometric\nparameters as calibrate kinematics finds them; prints the relative error e' "
       "the\ncalibrated models leave (Table 2 layout) beside the rigid T_C's, on the fitting "
       "points\nand on held-out ones. Writes the calibrated cell ({output}; for grid, program and "
       "simulate\n--plan-cell) and, with {corrected_plan}, the plan's points with the calibrated "
       "models'\njoint values (for coreg program)."},
      {"calibrate validate",
       "how well a robot model (a calibrated description, or a preset) predicts a "
       "separate\nmeasurement series: the error statistics beside the nominal model's on the same "
       "points;\nwith {cell}, both robots of a calibrated cell on a paired measurement, pair by "
       "pair"},
      {"calibrate kinematics",
       "one robot's base pose (tracker frame), flange -> point offset and geometric "
       "parameters\n(DH deltas of every row, joint zero offsets, Hayati's tilt for parallel axes) "
       "from\ntracker measurements of a point on its flange, by Levenberg-Marquardt "
       "(Ceres);\nparameters the data cannot separate are fixed and listed. Writes a robot "
       "description\n(the calibrated rows, readable wherever a robot file is) with a 'calibration' "
       "section."},
      {"compare",
       "Runs several registration methods on one problem (paired points, or two point "
       "clouds),\noptionally perturbed over seeds, and prints them side by side: errors against a "
       "known\ntransform, residuals, k-fold held-out residuals (paired problems), inliers, "
       "iterations,\nrun time. Lengths in mm, angles in deg."},
      {"compensate",
       "Estimates the compensation transform T_C from paired tool and workpiece measurements.\nC "
       "is fitted in B_T with p_W = C * p_T; T_C = inverse(B_T_T_B_W) * C * B_T_T_B_W (frame "
       "B_W);\nEq. 5 gives the corrected base transform B_T_T'_B_W = B_T_T_B_W * T_C; the "
       "residuals after\nare e' = p_T - inverse(C) * p_W (Table 2)."},
      {"grid",
       "The measurement plan of the paper's Figure 4: the cell's box is walked at a constant "
       "step\nfrom bottom to top (z outer, y middle, x inner, x direction toggled on every row); a "
       "point\nis kept when both robots reach it by inverse kinematics, reflector in its "
       "measuring\norientation, every joint inside its limits less the margin. Output: CSV with a "
       "header\nid,x,y,z (reflector in B_T, mm), tool_A1..tool_A6, workpiece_A1..workpiece_A6 "
       "(deg)."},
      {"map",
       "Accuracy maps (the paper's Figure 8): every measurement point with a line along "
       "one\ndeviation component (x_e, y_e, z_e; eps: the whole vector e), its length the "
       "deviation\ntimes a scale printed on the image, coloured by a heat map of the absolute "
       "value, with a\ncolour bar in mm. PNG files map_<component>_<view>_before.png (and "
       "_after.png for a\ncompensation; before and after share one colour range and one line "
       "scale). {kind} field: a\nheat map of each z layer's field instead, interpolated between "
       "its points, with contours\n(field_<component>_layer<k>_z<z>_<before|after|after_own-"
       "range>.png)."},
      {"program",
       "A robot program that walks a plan of coreg grid: for every point in path order a "
       "PTP\nmotion (exact stop) with the plan's axis values, then WAIT SEC so that the tracker "
       "can\nmeasure. krl: NAME.src and NAME.dat (KUKA KRL; the .dat declares each point as "
       "E6AXIS\nXPn with the plan id as comment); csv: NAME.csv with id,A1..A6 (deg)."},
      {"register",
       "Registers the point file SOURCE onto TARGET: the rigid T_target_source with target = T "
       "*\nsource, by PCL's ICP family, GICP or NDT (no pairing needed), from known "
       "pairs, or\nglobally from no guess (features, RANSAC, refinement). Lengths are mm for text files; "
       "a PCD or\nPLY file names no unit, so without {unit} "
       "its\nlengths are reported in its own (PCL's clouds: metres). NaN points (organised clouds) "
       "are left out and counted."},
      {"report",
       "One folder with index.html: Tables 1 and 2 beside the paper's, T_C and the corrected "
       "base\ntransform in all their forms, the rejected pairs, every figure (accuracy maps, "
       "deviations\nper point, box plot, and the measurement path with {plan}) and the command and "
       "version\nthat made it. No network access needed to view it."},
      {"simulate",
       "A laser tracker measuring two simulated robots at every point of a plan. The "
       "robots\ndiffer from their nominal models by the cell's simulation section: a true base "
       "transform\nB_T_T_B_W * T_C, DH deltas and joint zero offsets, joint compliance under "
       "gravity,\nreflector offsets; each measurement adds the robot's repeatability and the "
       "tracker's\nnoise, optionally gross outliers. Writes into DIR: tool.csv, workpiece.csv "
       "(id,x,y,z,\nframe S, mm), tool_base.json (S_T_B_T), workpiece_base.json (nominal "
       "S_T_B_W),\ntruth.json (every true value), truth_points.csv. The same seed gives the same "
       "bytes."},
  };
  return t;
}

const std::set<std::string>& names() {
  static const std::set<std::string> n = [] {
    std::set<std::string> s;
    for (const auto& [key, help] : table()) s.insert(parameter_name(key));
    return s;
  }();
  return n;
}

}  // namespace

const std::string& parameter_help(const std::string& key) {
  const auto it = table().find(key);
  if (it == table().end()) throw std::logic_error("no parameter " + key);
  return it->second;
}

const std::string& job_help(const std::string& job) {
  const auto it = jobs().find(job);
  if (it == jobs().end()) throw std::logic_error("no job " + job);
  return it->second;
}

bool is_parameter(const std::string& key) {
  return table().count(key) > 0;
}

std::string parameter_name(const std::string& key) {
  return key.substr(key.rfind('.') + 1);
}

bool is_parameter_name(const std::string& name) {
  return names().count(name) > 0;
}

std::string name_parameters(std::string message,
                            const std::function<std::string(const std::string&)>& name_of) {
  for (std::size_t open = message.find('{'); open != std::string::npos;
       open = message.find('{', open + 1)) {
    const std::size_t close = message.find('}', open);
    if (close == std::string::npos) break;
    const std::string name = message.substr(open + 1, close - open - 1);
    if (!is_parameter_name(name)) continue;
    const std::string shown = name_of(name);
    message.replace(open, close - open + 1, shown);
    open += shown.empty() ? 0 : shown.size() - 1;
  }
  return message;
}

std::vector<std::string> parameter_keys() {
  std::vector<std::string> k;
  for (const auto& [key, help] : table()) k.push_back(key);
  return k;
}

}  // namespace coreg
