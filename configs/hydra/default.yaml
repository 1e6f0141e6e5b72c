run:
  dir: ${paths.log_dir}/${task_name}/runs/${now:%Y-%m-%d_%H-%M-%S-%f}
sweep:
  dir: ${paths.log_dir}/${task_name}/multiruns/${now:%Y-%m-%d_%H-%M-%S-%f}
  subdir: ${hydra.job.num}
job:
  chdir: false
callbacks:
  # a launcher setting the plugin would refuse mid-sweep is refused first, by name
  launcher_settings:
    _target_: navfail.cli.LauncherSettings
