# NAVFAIL_ROOT is set by the scripts to the repository root.
root_dir: ${oc.env:NAVFAIL_ROOT,.}
cache_dir: ${oc.env:NAVFAIL_CACHE_DIR,${paths.root_dir}/.cache}
log_dir: ${paths.root_dir}/logs
checkpoint_dir: ${paths.root_dir}/checkpoints
output_dir: ${hydra:runtime.output_dir}
