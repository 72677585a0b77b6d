"""The `slotlifter` command."""
