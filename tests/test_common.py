"""scikit-learn's common checks over every public estimator and transformer.

Each estimator is listed with the checks it is expected to fail and why: most
of them read named columns of a synchronized frame, or a recording, where the
checks feed unnamed arrays; the networks and the filter work on rows in time
order, where the checks shuffle and subsample them. A check that starts to
pass is reported (``xfail`` is strict in ``parametrize_with_checks``).
"""

import warnings

import pytest
from sklearn.linear_model import LinearRegression
from sklearn.utils.estimator_checks import parametrize_with_checks

from seq2seq_pose import (
    CmTokenizer,
    DataWarning,
    LidarDecimator,
    LSTMOrientationRegressor,
    MecanumOdometry,
    MedianSlopeFilter,
    OdometryRelative,
    PoseFusion,
    PoseModel,
    PoseTracker,
    QuatToYaw,
    ScanMatcher,
    SelectColumns,
    Seq2SeqPositionTranslator,
    SyncTopics,
)
from seq2seq_pose.motion import MotionFeatures

ORIENTATION_TINY = {
    "window": 3,
    "hidden_sizes": (4, 2),
    "max_epochs": 2,
    "random_state": 0,
}
POSITION_TINY = {
    "embedding_dim": 6,
    "hidden_size": 8,
    "max_epochs": 2,
    "random_state": 0,
}


def _same(reason: str, checks, specific=None) -> dict:
    """``{check: reason}`` for checks failing for one reason, plus others."""
    return {**dict.fromkeys(checks, reason), **(specific or {})}


TIME_ORDER = {
    "check_methods_sample_order_invariance": (
        "rows are time steps: each prediction depends on the window of the "
        "rows before it, so shuffling the rows changes the predictions"
    ),
    "check_methods_subset_invariance": (
        "rows are time steps: a subset of rows has other windows (the rows "
        "before it are missing or padded)"
    ),
}
# Default windows filter the predictions of rows that are not in time order
# (the common checks shuffle, subsample and score random rows).
FILTER_WINDOWS = {
    "check_regressors_train": "predictions are median-filtered across random "
    "rows, so the R^2 of a LinearRegression on i.i.d. data drops below 0.5",
    "check_methods_subset_invariance": "a row's filtered prediction depends on "
    "its neighbours, so predicting a subset changes it",
    "check_methods_sample_order_invariance": "the filter works in time order: "
    "shuffling the rows changes every window",
}
BY_NAME = (
    "selects columns by name: needs a pandas.DataFrame (a synchronized "
    "frame), the check feeds an unnamed array"
)
TICKS = (
    "reads a frame of encoder ticks with a 'stamp' column by name, the "
    "check feeds an unnamed array"
)
STATELESS_NOTHING = (
    "fit does not read X (stateless), so it refuses nothing; transform checks the ticks"
)
STATELESS = "fit does not read X (stateless); transform checks the ticks"
NO_FEATURES = (
    "fit learns nothing from the frame (the kinematics are parameters): "
    "no n_features_in_"
)
ODOMETRY_COLUMNS = (
    "reads the odometry columns of a synchronized frame by name, the check "
    "feeds an unnamed array"
)
UNFITTED = "predict before fit raises AttributeError (estimator_), not NotFittedError"
POSE_TOPICS = (
    "reads the odometry and measurement topics of a synchronized frame by "
    "name, the check feeds an unnamed array"
)
RECORDING = "takes a recording (dict of topic frames), not an array"
FRAME_OR_RECORDING = {
    "SelectColumns": _same(
        BY_NAME,
        [
            "check_complex_data",
            "check_dict_unchanged",
            "check_dont_overwrite_parameters",
            "check_dtype_object",
            "check_estimator_sparse_array",
            "check_estimator_sparse_matrix",
            "check_estimator_sparse_tag",
            "check_estimators_dtypes",
            "check_estimators_empty_data_messages",
            "check_estimators_fit_returns_self",
            "check_estimators_overwrite_params",
            "check_estimators_pickle",
            "check_f_contiguous_array_estimator",
            "check_fit2d_1feature",
            "check_fit2d_1sample",
            "check_fit2d_predict1d",
            "check_fit_check_is_fitted",
            "check_fit_idempotent",
            "check_fit_score_takes_y",
            "check_methods_sample_order_invariance",
            "check_methods_subset_invariance",
            "check_n_features_in",
            "check_n_features_in_after_fitting",
            "check_pipeline_consistency",
            "check_positive_only_tag_during_fit",
            "check_readonly_memmap_input",
            "check_transformer_data_not_an_array",
            "check_transformer_general",
            "check_transformer_preserve_dtypes",
        ],
    ),
    "MotionFeatures": _same(
        BY_NAME,
        [
            "check_complex_data",
            "check_dict_unchanged",
            "check_dont_overwrite_parameters",
            "check_dtype_object",
            "check_estimator_sparse_array",
            "check_estimator_sparse_matrix",
            "check_estimator_sparse_tag",
            "check_estimators_dtypes",
            "check_estimators_empty_data_messages",
            "check_estimators_fit_returns_self",
            "check_estimators_overwrite_params",
            "check_estimators_pickle",
            "check_f_contiguous_array_estimator",
            "check_fit2d_1feature",
            "check_fit2d_1sample",
            "check_fit2d_predict1d",
            "check_fit_check_is_fitted",
            "check_fit_idempotent",
            "check_fit_score_takes_y",
            "check_methods_sample_order_invariance",
            "check_methods_subset_invariance",
            "check_n_features_in",
            "check_n_features_in_after_fitting",
            "check_pipeline_consistency",
            "check_positive_only_tag_during_fit",
            "check_readonly_memmap_input",
            "check_transformer_data_not_an_array",
            "check_transformer_general",
            "check_transformer_preserve_dtypes",
        ],
    ),
    "MecanumOdometry": _same(
        TICKS,
        [
            "check_dict_unchanged",
            "check_dtype_object",
            "check_estimators_dtypes",
            "check_estimators_pickle",
            "check_f_contiguous_array_estimator",
            "check_fit2d_predict1d",
            "check_fit_idempotent",
            "check_fit_score_takes_y",
            "check_methods_sample_order_invariance",
            "check_methods_subset_invariance",
            "check_pipeline_consistency",
            "check_transformer_data_not_an_array",
            "check_transformer_general",
            "check_transformers_unfitted_stateless",
        ],
        {
            "check_complex_data": STATELESS_NOTHING,
            "check_estimator_sparse_tag": STATELESS,
            "check_estimators_empty_data_messages": STATELESS,
            "check_estimators_nan_inf": STATELESS,
            "check_fit1d": STATELESS,
            "check_n_features_in": NO_FEATURES,
            "check_n_features_in_after_fitting": NO_FEATURES,
        },
    ),
    "PoseFusion": _same(
        POSE_TOPICS,
        [
            "check_complex_data",
            "check_dict_unchanged",
            "check_dont_overwrite_parameters",
            "check_dtype_object",
            "check_estimator_sparse_array",
            "check_estimator_sparse_matrix",
            "check_estimator_sparse_tag",
            "check_estimators_dtypes",
            "check_estimators_empty_data_messages",
            "check_estimators_fit_returns_self",
            "check_estimators_overwrite_params",
            "check_estimators_pickle",
            "check_f_contiguous_array_estimator",
            "check_fit2d_1feature",
            "check_fit2d_1sample",
            "check_fit2d_predict1d",
            "check_fit_check_is_fitted",
            "check_fit_idempotent",
            "check_fit_score_takes_y",
            "check_methods_sample_order_invariance",
            "check_methods_subset_invariance",
            "check_n_features_in",
            "check_n_features_in_after_fitting",
            "check_pipeline_consistency",
            "check_positive_only_tag_during_fit",
            "check_readonly_memmap_input",
        ],
    ),
    "OdometryRelative": _same(
        ODOMETRY_COLUMNS,
        [
            "check_complex_data",
            "check_dict_unchanged",
            "check_dont_overwrite_parameters",
            "check_dtype_object",
            "check_estimator_sparse_array",
            "check_estimator_sparse_matrix",
            "check_estimator_sparse_tag",
            "check_estimators_dtypes",
            "check_estimators_empty_data_messages",
            "check_estimators_fit_returns_self",
            "check_estimators_nan_inf",
            "check_estimators_overwrite_params",
            "check_estimators_pickle",
            "check_f_contiguous_array_estimator",
            "check_fit2d_1feature",
            "check_fit2d_1sample",
            "check_fit2d_predict1d",
            "check_fit_check_is_fitted",
            "check_fit_idempotent",
            "check_fit_score_takes_y",
            "check_methods_sample_order_invariance",
            "check_methods_subset_invariance",
            "check_n_features_in",
            "check_n_features_in_after_fitting",
            "check_pipeline_consistency",
            "check_positive_only_tag_during_fit",
            "check_readonly_memmap_input",
            "check_regressor_data_not_an_array",
            "check_regressors_int",
            "check_regressors_no_decision_function",
            "check_regressors_train",
            "check_requires_y_none",
            "check_supervised_y_2d",
        ],
        {
            "check_estimators_unfitted": UNFITTED,
        },
    ),
    "PoseModel": _same(
        RECORDING,
        [
            "check_complex_data",
            "check_dict_unchanged",
            "check_dont_overwrite_parameters",
            "check_dtype_object",
            "check_estimator_sparse_array",
            "check_estimator_sparse_matrix",
            "check_estimator_sparse_tag",
            "check_estimators_dtypes",
            "check_estimators_empty_data_messages",
            "check_estimators_fit_returns_self",
            "check_estimators_nan_inf",
            "check_estimators_overwrite_params",
            "check_estimators_pickle",
            "check_f_contiguous_array_estimator",
            "check_fit2d_1feature",
            "check_fit2d_1sample",
            "check_fit2d_predict1d",
            "check_fit_check_is_fitted",
            "check_fit_idempotent",
            "check_fit_score_takes_y",
            "check_methods_sample_order_invariance",
            "check_methods_subset_invariance",
            "check_n_features_in",
            "check_n_features_in_after_fitting",
            "check_pipeline_consistency",
            "check_positive_only_tag_during_fit",
            "check_readonly_memmap_input",
        ],
    ),
}

ESTIMATORS = [
    # With no topic to act on, any 2D array passes through unchanged.
    SyncTopics(),
    LidarDecimator(steps={}),
    QuatToYaw(topics=()),
    SelectColumns(),
    # Integer output is declared with preserves_dtype=[], which makes
    # scikit-learn skip the dtype-preservation check instead of failing it.
    CmTokenizer(),
    CmTokenizer(scale={"*": 10.0, "x1": 1.0}, clip=None),
    MecanumOdometry(),
    LSTMOrientationRegressor(**ORIENTATION_TINY),
    Seq2SeqPositionTranslator(**POSITION_TINY),
    MedianSlopeFilter(LinearRegression(), median_window=1, slope_window=1),
    MedianSlopeFilter(LinearRegression()),
    OdometryRelative(LinearRegression(), base=("x0",)),
    PoseFusion(),
    PoseModel(),
    # Synchronized frames only (two_d_array=False in their tags): the checks
    # that feed arrays are skipped, the API checks run.
    ScanMatcher(),
    PoseTracker(candidates=["odometry"]),
    MotionFeatures(),
]


def expected_failures(estimator) -> dict:
    name = type(estimator).__name__
    if name == "LSTMOrientationRegressor":
        return TIME_ORDER
    if name == "MedianSlopeFilter":
        return FILTER_WINDOWS if estimator.median_window > 1 else {}
    return FRAME_OR_RECORDING.get(name, {})


@pytest.mark.usefixtures("one_torch_thread")
@parametrize_with_checks(ESTIMATORS, expected_failed_checks=expected_failures)
def test_common_checks(estimator, check):
    with warnings.catch_warnings():
        # random data: the tokenizers' unknown words and clipped values
        warnings.simplefilter("ignore", DataWarning)
        check(estimator)
