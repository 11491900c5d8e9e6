"""GridSearchCV over our pipelines on a Dask cluster, through joblib."""

import numpy as np
import pytest
from sklearn.model_selection import GridSearchCV, TimeSeriesSplit

from seq2seq_pose import SyncTopics
from seq2seq_pose.datasets import make_monarch_run
from seq2seq_pose.metrics import get_scorer
from seq2seq_pose.pipelines import make_orientation_pipeline, orientation_target

distributed = pytest.importorskip("dask.distributed")
joblib = pytest.importorskip("joblib")


def _search():
    pipe = make_orientation_pipeline(
        model__estimator__max_epochs=2, model__estimator__random_state=0
    )
    return GridSearchCV(
        pipe,
        {"model__median_window": [1, 15], "model__estimator__hidden_sizes": [(4, 1)]},
        cv=TimeSeriesSplit(n_splits=2),
        scoring=get_scorer("neg_yaw_rmse_degrees"),
    )


def _torch_threads():
    import torch

    return torch.get_num_threads()


@pytest.mark.slow  # a cluster of 2 processes: 153 s on a loaded 2-core machine
def test_grid_search_on_a_local_cluster_matches_n_jobs_1():
    frame = SyncTopics().fit_transform(make_monarch_run(10.0, random_state=0))
    y = orientation_target(frame)
    serial = _search().fit(frame, y)
    # two worker processes of one thread each: torch threads inside workers
    # follow the worker's thread count, so the cores are not oversubscribed
    with (
        distributed.LocalCluster(
            n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
        ) as cluster,
        distributed.Client(cluster) as client,
    ):
        threads = client.run(_torch_threads)
        assert set(threads.values()) == {1}
        with joblib.parallel_backend("dask"):
            parallel = _search().fit(frame, y)
    np.testing.assert_allclose(
        parallel.cv_results_["mean_test_score"],
        serial.cv_results_["mean_test_score"],
        rtol=1e-5,
    )
    assert parallel.best_params_ == serial.best_params_
