"""The identification layer (Section 5.1, Eqs. 30-31, Fig. 16): the biased PRBS excitation,
virtual experiments on the simulator, and the fit of ARMAX and the Eq. 7 structure.

See docs/identification.md.
"""

from .excitation import Excitation, excitation
from .experiment import experiment, experiment_closed_loop
from .fit import PlantFit, fit, identified_design
from .structure import physical_model, zoh_response

__all__ = ["Excitation", "PlantFit", "excitation", "experiment", "experiment_closed_loop", "fit",
           "identified_design", "physical_model", "zoh_response"]
