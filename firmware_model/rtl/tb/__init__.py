"""The testbench: the Verilog harness ``rings_tb.v``, the cocotb test
(:mod:`.cocotb_channel`), the verdict (:mod:`.compare`) and the runner (:mod:`.run`)."""
