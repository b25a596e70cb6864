"""The Dask distributed backend writes the same file as the local one (against a LocalCluster)."""

import distributed  # noqa: E402  (a core dependency: fail, do not skip, if it is missing)

from auvsim.data import generate as datagen
from tests.data.test_datagen import arrays, assert_same, tiny


def test_dask_local_cluster_gives_identical_dataset(tmp_path):
    local = tmp_path / "local.h5"
    datagen.generate(tiny(trajectories=3), local, progress=False)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        remote = tmp_path / "dask.h5"
        datagen.generate(
            tiny(trajectories=3, batch_size=1), remote, scheduler=cluster.scheduler_address, progress=False
        )
    assert_same(arrays(local), arrays(remote))
