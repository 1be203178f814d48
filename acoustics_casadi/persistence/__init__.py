"""persistence: the typed results of a run (``results``: what ``results.json`` holds) and the
files they go to (``files``: JSON/CSV writers, the results-folder marker, the atomic output
folder)."""
