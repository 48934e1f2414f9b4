"""Benchmarks of uavcore (docs/requirements.md: Performance): cost kernel, terrain generation, optimizer overhead.

Run them with ``uav-bench bench``; they print measured figures and ratios measured in the
same run. None of them is a timed test.
"""
