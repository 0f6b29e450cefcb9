"""Studies: scripts that compose kinematics, planning and optim into results.

Importing the package (``python -m studies.<name>`` does, before any of its modules
imports numpy) sets one BLAS/OpenMP thread per process unless the environment already
says how many (:data:`BLAS_THREAD_VARIABLES`): the matrices here are small (6 joints, a
few hundred samples), the parallelism is the sweep's worker processes, and numpy's
OpenBLAS pool (one thread per core by default) spins in ``sched_yield`` beside the
solver. A septic minimum time and minimum energy on ``paper_joints123`` on the 2-core
machine: 29.3 s CPU (3.4 s system; 292 000 ``sched_yield`` calls under ``strace``) with
the default pool and 19.7 s with one thread, load 0.5-4; back to back at load 6-6.5,
17.3 and 17.0 s against 13.7 and 12.9 s, wall 49-51 s against 32-39 s. The thread count
also moved the results' last bits (T_min 6.6e-12 relative, E_min 3.9e-9): with one
thread they no longer depend on the machine's core count. The sweep's workers inherit
the setting; a numpy imported before this package keeps its pool (set the variables
before starting Python there).
"""

import os as _os

#: The thread-count variables of OpenBLAS, MKL and OpenMP, each set to 1 when unset.
BLAS_THREAD_VARIABLES = ("OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "OMP_NUM_THREADS")
for _name in BLAS_THREAD_VARIABLES:
    _os.environ.setdefault(_name, "1")
