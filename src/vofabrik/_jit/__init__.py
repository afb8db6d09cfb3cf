"""Numba plumbing: the kernel decorator, compile-time accounting and the cache guard."""
