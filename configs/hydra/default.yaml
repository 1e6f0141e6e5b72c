run:
  dir: ${paths.log_dir}/${task_name}/runs/${now:%Y-%m-%d_%H-%M-%S-%f}
sweep:
  dir: ${paths.log_dir}/${task_name}/multiruns/${now:%Y-%m-%d_%H-%M-%S-%f}
  subdir: ${hydra.job.num}
job:
  chdir: false
callbacks:
  # refused first, by name: a new top-level setting (+foo=1), and a launcher setting
  # the plugin would refuse mid-sweep
  settings_check:
    _target_: navfail.cli.SettingsCheck
  # a sweep of scripts/train.py ends with one table over its runs (sweep_summary.md/.csv)
  sweep_summary:
    _target_: navfail.cli.SweepSummary
help:
  # the groups of this job only (navfail.cli.job_config_groups), not every folder of configs/
  template: |
    ${hydra.help.header}
    == Configuration groups ==
    Compose your configuration from those groups (group=option)

    ${navfail_groups:}

    == Config ==
    Override anything in the config (foo.bar=value)

    $CONFIG

    ${hydra.help.footer}
