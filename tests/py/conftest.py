"""What every test module here shares, set up once before any is imported: flexarm_py importable
(tools/ first on sys.path). The shared paths, the network-namespace marker and the SIL harness are
in support/ (support.paths, support.sil), imported from there; test modules import no other test
module."""

from __future__ import annotations

import sys

from support.paths import TOOLS

sys.path.insert(0, str(TOOLS))
