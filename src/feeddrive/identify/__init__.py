"""The identification layer (Section 5.1, Eqs. 30-31, Fig. 16): the biased PRBS excitation,
virtual experiments on the simulator, the fit of ARMAX and the Eq. 7 structure, and the
rigid-body and friction fit of closed-loop position logs (IDIM-LS).

See docs/identification.md.
"""

from .excitation import Excitation, excitation
from .experiment import experiment, experiment_closed_loop, experiment_rigid
from .fit import PlantFit, fit, identified_design
from .responses import fit_responses, force_trace
from .rigid import RigidFit, rigid_design, rigid_fit, validate
from .structure import physical_model, zoh_response

__all__ = ["Excitation", "PlantFit", "RigidFit", "excitation", "experiment",
           "experiment_closed_loop", "experiment_rigid", "fit", "fit_responses", "force_trace",
           "identified_design",
           "physical_model", "rigid_design", "rigid_fit", "validate", "zoh_response"]
