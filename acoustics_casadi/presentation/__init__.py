"""presentation: what a person looks at. The figures of a run (``figureset``, ``figures*``, one
style), ``report.md`` (``report``) and the self-contained ``report.html`` (``html``), and the
robustness study's figures; all drawn from typed results, none of them computes physics."""
