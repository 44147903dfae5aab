"""Best protection when no plan tolerates every failure-prone joint (docs/design.md §17): the
search over smaller joint sets, above the methods it plans with and the fault injection it
measures coverage by."""
