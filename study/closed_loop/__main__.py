"""``python -m study.closed_loop ...``"""

from study.closed_loop.job import main

main()
