"""What runs the project rather than the paper's science: the result cache keyed on inputs
(``cache``), atomic files (``io``), where things live (``paths``), input checks (``checks``),
the sweep runner (``sweeps``), the notebook runner behind ``nox -s reproduce`` (``reproduce``),
its summary (``summary``) and small statistics (``stats``). Imports nothing of the paper's
core or of the studies."""
