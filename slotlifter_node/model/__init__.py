"""The SlotLifter model: pure tensors in, tensors out (no file I/O, logging, ROS or simulator).

Stages, in data-flow order: `encoder` (9-channel ResUNet), `slot_attention`, `sampling`,
`lifting` (+ `embeddings`), `decoder` (allocation transformer, point-slot mapping, density,
colour), `render` (volume rendering, no parameters); `slotlifter.SlotLifter` wires them.
"""
