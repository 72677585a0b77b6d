"""The transport-agnostic perception node: parameters, synchronisation, back-pressure, wiring."""
