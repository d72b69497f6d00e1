"""Files, clocks and the end of the process: the leaf of the application.

Reading a campaign folder as untrusted input and OS errors as one line (:mod:`.safe_io`),
checks of the arguments before anything runs (:mod:`.preflight`), the cooperative wall-time
limit of a run (:mod:`.timeout`) and how the command line ends (:mod:`.exits`). Imports only
:mod:`scenarios.errors`.
"""
