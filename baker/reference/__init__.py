"""Float64 NumPy references: the kernels' twins, the ground truth and the
book's listings.  Nothing in this folder imports pyopencl (tests/test_structure.py)."""
