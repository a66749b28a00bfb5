"""femcheck: a validation harness that cross-checks finite element frameworks.

The harness package: the Problem/Solution contracts, comparisons, convergence studies,
checks, reports and the ``femcheck`` command.
"""

__version__ = "0.1.0"

# In a checkout the floors are folders beside femcheck/ (installed, they are femcheck's
# subpackages): femcheck.cases is ./cases, found through femcheck's __path__.
import os as _os

_ROOT = _os.path.dirname(_os.path.dirname(_os.path.abspath(__file__)))
if all(_os.path.isdir(_os.path.join(_ROOT, _floor)) for _floor in
       ("contracts", "reference", "cases", "adapters")):
    __path__.append(_ROOT)
