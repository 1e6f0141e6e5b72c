"""Import ROS 1 / ROS 2 bags as an episode log (Parquet) navfail trains on.

    python scripts/import_bag.py bags=run1/ out=runs.parquet
    python scripts/import_bag.py bags=bags_folder/ out=runs.parquet bag.topics.cmd=/cmd_vel
    python scripts/import_bag.py bags=... out=... bag.topics.odom=/robot/odom \\
        bag.beam_angles_deg=[-60,-30,0,30,60]

No ROS installation is needed (the ``rosbags`` library reads the bags). Then
``python scripts/train.py data=logs data.path=runs.parquet``; ``docs/logs.md``.
"""

from navfail.cli import set_project_root
from navfail.jobs.import_bag import main

set_project_root(__file__)

if __name__ == "__main__":
    main()
