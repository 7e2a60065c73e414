"""The coupled problem: one static start, one recorder and one result for every solver.

:mod:`~models.coupling.monolithic` couples the catenary and the pantograph in one step (the
reference); :mod:`~models.coupling.slaves` steps them as separate co-simulation units (what the
FMUs wrap). Both start from :mod:`~models.coupling.start` and record through
:mod:`~models.coupling.record`.
"""
