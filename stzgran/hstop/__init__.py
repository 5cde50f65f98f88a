"""H_stop(θ) methods: the exact closed form, linear stability, the nonlinear steady
threshold, the dynamic verdict and the fixed-point baseline, behind one sweep.
"""
