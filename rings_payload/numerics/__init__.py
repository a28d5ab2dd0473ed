"""Phase arithmetic shared by the emulator and the ground: split-precision products and
phasor recursions between exact anchors."""
