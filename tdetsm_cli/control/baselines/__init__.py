"""The model-based baselines: reference controllers that know the arm's dynamics.

Every other law of tdetsm is model-free (``controllers.py``, ``laws/``): it is handed the
measurement, the reference and the last torque, and a test holds that it imports no dynamics
library.  The laws here are the exception, on purpose: each loads its own nominal model from
the URDF file (Pinocchio), with a stated model error, and never receives the plant's.  They
are kept in this package, apart from the model-free family, so that the boundary test stays
strict for every other law.

Each module declares what a law module of laws/ does (laws/__init__.py), its controller class
as ``Law``. ``BASELINES`` maps each baseline's name to its module, in RANK order: ctc
(computed torque, ``ctc.CTC``), slotine-li (Slotine and Li's adaptive law,
``slotine_li.SlotineLi``).
"""

from __future__ import annotations

from ..laws import laws_in

BASELINES = laws_in(__name__, __path__)

__all__ = ["BASELINES"]
