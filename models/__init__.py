"""Physics core of the pantograph–catenary simulator.

Plain numpy/scipy: the finite-element catenary (:mod:`models.catenary`), the lumped-mass pantograph
(:mod:`models.pantograph`), the penalty contact (:mod:`models.contact`), the time integrator
(:mod:`models.integrators`) and the monolithic reference solver (:mod:`models.monolithic`).
This package never imports FMI code; the FMUs in ``fmus/`` wrap it.
"""
