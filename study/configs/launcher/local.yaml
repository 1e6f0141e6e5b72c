# Worker processes on this machine (the default; nothing to start by hand). Each task
# (one cross-validation, or the closed loop) runs with threads_per_task threads, so the
# stored results are the same bytes whatever the number of workers.
name: local
workers: ${oc.decode:${oc.env:NAVFAIL_WORKERS,0}}  # 0: one per core (cores // threads_per_task); 1: here, in turn
threads_per_task: 1
