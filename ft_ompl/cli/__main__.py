"""`python -m ft_ompl.cli`: the same as the `ft-ompl` console script."""

from ft_ompl.cli import main

raise SystemExit(main())
