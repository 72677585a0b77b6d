"""Example downstream clients of the node's output."""
