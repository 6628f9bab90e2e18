"""What keytraj needs around the pipeline at run time, apart from the method itself.

- :mod:`~keytraj._runtime.numba_cache`: where numba caches the compiled kernels;
- :mod:`~keytraj._runtime.warmup`: a first run's parallel compilation of the HMM kernels;
- :mod:`~keytraj._runtime.progress`: progress bars on a terminal;
- :mod:`~keytraj._runtime.timings`: the CPU and wall time of each step (Tables II, III);
- :mod:`~keytraj._runtime.files`: atomic writes, staged outputs and output-target checks.
"""
