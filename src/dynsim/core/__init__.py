"""The vocabulary every layer speaks: errors, symbols, the SymPy/SymEngine bridge, sparse rows,
random-point checks, printing, progress, input signals, events and the expression parser.
Imports nothing of dynsim above it."""
