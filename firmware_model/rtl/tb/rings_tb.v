// RINGS testbench harness (firmware_model/rtl/tb): drives the ADC codes of a golden vector
// into the DUT, one sample per clock, with 1PPS pulses, and logs every stage's output with
// the clock it appeared in.  cocotb (cocotb_channel.py) writes the configuration, releases
// reset, raises `run` and, when `done` rises, compares the logs with the vector.
// The DUT is `RINGS_TOP (default rings_channel) with the port list of firmware_model/README.md
// ("RTL port contract"); its parameters come from rings_params.vh (generated), the stimulus
// sizes from tb_params.vh (N_SAMPLES, N_PPS, TAIL_CLOCKS: written by the runner).
`timescale 1ns / 1ps
`ifndef RINGS_TOP
`define RINGS_TOP rings_channel
`endif
module rings_tb;
`include "rings_params.vh"
`include "tb_params.vh"
    localparam K = HB_COUNT > 0 ? HB_COUNT : 1;
    localparam FW = TS_FRAC_BITS > 0 ? TS_FRAC_BITS : 1;

    reg clk = 1'b0;
    always #5 clk = ~clk;
    reg rst = 1'b1;
    reg cfg_we = 1'b0;
    reg [15:0] cfg_addr = 16'h0;
    reg [63:0] cfg_data = 64'h0;
    reg run = 1'b0;
    reg done = 1'b0;

    reg [31:0] stim [0:N_SAMPLES-1];          // {code_i[15:0], code_q[15:0]}
    reg [63:0] ppsm [0:N_PPS-1];              // {ADC sample index, TDC fraction}
    initial $readmemh("stim.hex", stim);
    initial $readmemh("pps.hex", ppsm);

    reg adc_valid = 1'b0;
    reg [ADC_BITS-1:0] adc_i = 0, adc_q = 0;
    reg pps = 1'b0;
    reg [FW-1:0] pps_frac = 0;
    integer n = 0, tail = 0, pk = 0;
    reg [63:0] cyc = 0;
    always @(posedge clk) cyc <= cyc + 1;

    always @(posedge clk) begin
        if (!run) begin
            n <= 0;
            tail <= 0;
            pk <= 0;
            adc_valid <= 1'b0;
            pps <= 1'b0;
            done <= 1'b0;
        end else if (!done) begin
            if (n < N_SAMPLES) begin
                adc_valid <= 1'b1;
                adc_i <= stim[n][31:16];
                adc_q <= stim[n][15:0];
                if (pk < N_PPS && ppsm[pk][63:32] == n) begin
                    pps <= 1'b1;
                    pps_frac <= ppsm[pk][31:0];
                    pk <= pk + 1;
                end else begin
                    pps <= 1'b0;
                end
                n <= n + 1;
            end else begin
                adc_valid <= 1'b0;
                pps <= 1'b0;
                tail <= tail + 1;
                if (tail == TAIL_CLOCKS) done <= 1'b1;
            end
        end
    end

    wire levels_valid, lo_valid, mixer_valid, cic_valid, fir_valid, requant_valid, latch_valid;
    wire signed [LEVEL_BITS-1:0] levels_i, levels_q;
    wire signed [LUT_AMP_BITS-1:0] lo_cos, lo_sin;
    wire signed [MIX_BITS-1:0] mixer_i, mixer_q, cic_i, cic_q;
    wire [K-1:0] hb_valid;
    wire [K*MIX_BITS-1:0] hb_i, hb_q;
    wire signed [FIR_OUT_BITS-1:0] fir_i, fir_q;
    wire signed [OUT_BITS-1:0] requant_i, requant_q;
    wire [63+TS_FRAC_BITS:0] latch;
    wire [31:0] cic_saturated, halfband_saturated, fir_saturated, requant_saturated;

    `RINGS_TOP #(`RINGS_PARAMS) dut (
        .clk(clk), .rst(rst), .cfg_we(cfg_we), .cfg_addr(cfg_addr), .cfg_data(cfg_data),
        .adc_valid(adc_valid), .adc_i(adc_i), .adc_q(adc_q), .pps(pps), .pps_frac(pps_frac),
        .levels_valid(levels_valid), .levels_i(levels_i), .levels_q(levels_q),
        .lo_valid(lo_valid), .lo_cos(lo_cos), .lo_sin(lo_sin),
        .mixer_valid(mixer_valid), .mixer_i(mixer_i), .mixer_q(mixer_q),
        .cic_valid(cic_valid), .cic_i(cic_i), .cic_q(cic_q),
        .hb_valid(hb_valid), .hb_i(hb_i), .hb_q(hb_q),
        .fir_valid(fir_valid), .fir_i(fir_i), .fir_q(fir_q),
        .requant_valid(requant_valid), .requant_i(requant_i), .requant_q(requant_q),
        .latch_valid(latch_valid), .latch(latch),
        .cic_saturated(cic_saturated), .halfband_saturated(halfband_saturated),
        .fir_saturated(fir_saturated), .requant_saturated(requant_saturated));

    // logs: "<clock> <I> <Q>" per output, opened when run rises, closed when done rises
    integer f_in, f_lv, f_lo, f_mx, f_cic, f_fir, f_rq, f_latch, f_cnt;
    always @(posedge run) begin
        f_in = $fopen("out_input.txt", "w");
        f_lv = $fopen("out_levels.txt", "w");
        f_lo = $fopen("out_lo.txt", "w");
        f_mx = $fopen("out_mixer.txt", "w");
        f_cic = $fopen("out_cic.txt", "w");
        f_fir = $fopen("out_fir.txt", "w");
        f_rq = $fopen("out_requant.txt", "w");
        f_latch = $fopen("out_latch.txt", "w");
    end
    reg first_in = 1'b1;
    always @(posedge clk) begin
        if (!run) first_in <= 1'b1;
        if (run && adc_valid && first_in) begin
            $fwrite(f_in, "%0d\n", cyc);
            first_in <= 1'b0;
        end
        if (run) begin
            if (levels_valid) $fwrite(f_lv, "%0d %0d %0d\n", cyc, levels_i, levels_q);
            if (lo_valid) $fwrite(f_lo, "%0d %0d %0d\n", cyc, lo_cos, lo_sin);
            if (mixer_valid) $fwrite(f_mx, "%0d %0d %0d\n", cyc, mixer_i, mixer_q);
            if (cic_valid) $fwrite(f_cic, "%0d %0d %0d\n", cyc, cic_i, cic_q);
            if (fir_valid) $fwrite(f_fir, "%0d %0d %0d\n", cyc, fir_i, fir_q);
            if (requant_valid) $fwrite(f_rq, "%0d %0d %0d\n", cyc, requant_i, requant_q);
            if (latch_valid) $fwrite(f_latch, "%0d %0d\n", cyc, latch);
        end
    end
    genvar s;
    generate
        for (s = 1; s <= HB_COUNT; s = s + 1) begin : hb_log
            integer f;
            reg [8*24:1] fname;
            wire signed [MIX_BITS-1:0] vi = hb_i[(s-1)*MIX_BITS +: MIX_BITS];
            wire signed [MIX_BITS-1:0] vq = hb_q[(s-1)*MIX_BITS +: MIX_BITS];
            always @(posedge run) begin
                $sformat(fname, "out_halfband%0d.txt", s);
                f = $fopen(fname, "w");
            end
            always @(posedge clk)
                if (run && hb_valid[s-1]) $fwrite(f, "%0d %0d %0d\n", cyc, vi, vq);
            always @(posedge done) $fclose(f);
        end
    endgenerate
    always @(posedge done) begin
        f_cnt = $fopen("out_counters.txt", "w");
        $fwrite(f_cnt, "cic_saturated %0d\nhalfband_saturated %0d\nfir_saturated %0d\n",
                cic_saturated, halfband_saturated, fir_saturated);
        $fwrite(f_cnt, "requant_saturated %0d\n", requant_saturated);
        $fclose(f_cnt);
        $fclose(f_in);
        $fclose(f_lv);
        $fclose(f_lo);
        $fclose(f_mx);
        $fclose(f_cic);
        $fclose(f_fir);
        $fclose(f_rq);
        $fclose(f_latch);
    end
endmodule
