"""The importers' import path ``models.importers``: the module :mod:`models.data.importers` itself."""

import sys

from models.data import importers

sys.modules[__name__] = importers
