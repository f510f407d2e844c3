"""BLAS in one thread for parashock's least-squares fits.

The fits' matrices are small (the force fit factors blocks of at most 32,768 rows
by 62 columns; the area fit, the joint and the pair fits solve systems of tens of
unknowns): a second BLAS thread gains nothing on them, and on a busy machine the
threads OpenBLAS spins up wait for cores that other work holds. On 2 cores with two
other jobs running, the paper extraction of the 43 shipped records took 12-37 s with
OpenBLAS's default threads and 0.9-1.3 s in one thread. The entry points of the
extraction and of the pair fit run under :func:`one_blas_thread`; the limit is
lifted when they return. threadpoolctl 3.8 or later finds the BLAS libraries loaded
at each call (numpy's and scipy's bundled OpenBLAS among them) and keeps nested and
concurrent limits apart.
"""

from __future__ import annotations

from threadpoolctl import threadpool_limits

__all__ = ["one_blas_thread"]

one_blas_thread = threadpool_limits.wrap(limits=1, user_api="blas")
"""Decorator: the function runs with BLAS limited to one thread (threadpoolctl)."""
