"""Mission files, the runner, metrics, plots and the ``quadhil`` command line."""
