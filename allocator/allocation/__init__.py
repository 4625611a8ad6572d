"""From settings and surrogates to a spec: the combination rule, the one problem for any set of parts, its solvers
(IPOPT and Clarabel), the statistical mode, process routes, and the spec of a solved problem."""
