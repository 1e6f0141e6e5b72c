"""``hydra/launcher=ray``: Hydra sweep jobs as Ray core tasks (navfail's Hydra plugin).

The launcher of Hydra's own repository (``hydra-ray-launcher``) pins ``cloudpickle<3``,
which joblib >= 1.5 (scikit-learn's) refuses, so navfail carries this one: Hydra's
joblib launcher with Ray core in place of joblib. ``ray.init`` takes
``hydra.launcher.ray.init.*`` (empty: a local cluster on every core;
``address=auto`` the cluster this machine belongs to) and each job is a
``ray.remote`` task with ``hydra.launcher.ray.remote.*`` (e.g. ``num_cpus``), as in
Hydra's plugin.
"""
