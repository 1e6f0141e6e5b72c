# Ray core tasks (pip install 'navfail[cluster]'). Empty address: a local Ray cluster,
# started and stopped by the run; address=auto joins the cluster this machine belongs
# to, address=ray://<head>:10001 a remote one. paths.cache_dir must then be a folder
# every node reads and writes (a shared file system).
name: ray
address: ""
num_cpus: 0           # of the local cluster it starts; 0: every core
threads_per_task: 1
