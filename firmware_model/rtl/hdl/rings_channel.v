// RINGS receiver: one tone channel with its ADC decoder and the 1PPS timestamp unit, the
// reference RTL of firmware_model/README.md ("RTL port contract").  Verilog-2005,
// synthesisable.  One ADC sample per clock at most (adc_valid).  Every width and ratio is a
// parameter that firmware_model/rtl/generate.py writes from the model (rings_params.vh); the
// defaults below are placeholders, never used.
//
// Configuration port (cfg_we, cfg_addr, cfg_data), written while rst is high:
//   0x0000 acc0    0x0001 L_s / U (updates per interval)    0x0002 number of intervals
//   0x0003 output gain word (Q.16)    0x0004 timestamp counter at ADC sample 0
//   0x1000 + i  F0[i]    0x2000 + i  F1[i]    0x3000 + l  FIR h[l]    0x4000 + l  half-band h[l]
module rings_channel #(
    parameter ADC_BITS = 8,
    parameter ADC_OFFSET = 0,
    parameter ADC_VLBI2 = 0,
    parameter LEVEL_BITS = 9,
    parameter [4*LEVEL_BITS-1:0] VLBI2_TABLE = 0,
    parameter ACC_BITS = 32,
    parameter LUT_ADDR_BITS = 10,
    parameter LUT_AMP_BITS = 12,
    parameter UPDATE_SAMPLES = 64,
    parameter SCHED_ADDR_BITS = 6,
    parameter MIX_BITS = 22,
    parameter CIC_ORDER = 3,
    parameter CIC_RATIO = 8,
    parameter CIC_DELAY = 1,
    parameter CIC_REG_BITS = 31,
    parameter [16*8-1:0] CIC_WIDTHS = 0,
    parameter [16*8-1:0] CIC_SHIFTS = 0,
    parameter CIC_OUT_SHIFT = 9,
    parameter HB_COUNT = 0,
    parameter HB_TAPS = 11,
    parameter HB_COEF_BITS = 18,
    parameter HB_ACC_BITS = 44,
    parameter [6*8-1:0] HB_LANES = 0,
    parameter [6*8-1:0] HB_DEPTH_BITS = 0,
    parameter FIR_TAPS = 31,
    parameter FIR_DEC = 2,
    parameter FIR_COEF_BITS = 16,
    parameter FIR_ACC_BITS = 43,
    parameter FIR_OUT_BITS = 23,
    parameter FIR_LANES = 1,
    parameter FIR_DEPTH_BITS = 6,
    parameter OUT_BITS = 16,
    parameter GAIN_BITS = 32,
    parameter GAIN_FRAC_BITS = 16,
    parameter TS_FRAC_BITS = 16
) (
    input  wire                           clk,
    input  wire                           rst,
    input  wire                           cfg_we,
    input  wire [15:0]                    cfg_addr,
    input  wire [63:0]                    cfg_data,
    input  wire                           adc_valid,
    input  wire [ADC_BITS-1:0]            adc_i,
    input  wire [ADC_BITS-1:0]            adc_q,
    input  wire                           pps,
    input  wire [(TS_FRAC_BITS > 0 ? TS_FRAC_BITS : 1)-1:0] pps_frac,
    output wire                           levels_valid,
    output wire signed [LEVEL_BITS-1:0]   levels_i,
    output wire signed [LEVEL_BITS-1:0]   levels_q,
    output wire                           lo_valid,
    output wire signed [LUT_AMP_BITS-1:0] lo_cos,
    output wire signed [LUT_AMP_BITS-1:0] lo_sin,
    output reg                            mixer_valid,
    output reg  signed [MIX_BITS-1:0]     mixer_i,
    output reg  signed [MIX_BITS-1:0]     mixer_q,
    output wire                           cic_valid,
    output wire signed [MIX_BITS-1:0]     cic_i,
    output wire signed [MIX_BITS-1:0]     cic_q,
    output wire [(HB_COUNT > 0 ? HB_COUNT : 1)-1:0]            hb_valid,
    output wire [(HB_COUNT > 0 ? HB_COUNT : 1)*MIX_BITS-1:0]   hb_i,
    output wire [(HB_COUNT > 0 ? HB_COUNT : 1)*MIX_BITS-1:0]   hb_q,
    output wire                           fir_valid,
    output wire signed [FIR_OUT_BITS-1:0] fir_i,
    output wire signed [FIR_OUT_BITS-1:0] fir_q,
    output reg                            requant_valid,
    output reg  signed [OUT_BITS-1:0]     requant_i,
    output reg  signed [OUT_BITS-1:0]     requant_q,
    output reg                            latch_valid,
    output reg  [63+TS_FRAC_BITS:0]       latch,
    output reg  [31:0]                    cic_saturated,
    output reg  [31:0]                    halfband_saturated,
    output reg  [31:0]                    fir_saturated,
    output reg  [31:0]                    requant_saturated
);
`ifdef RINGS_MUTATE_NCO_WIDTH
    localparam MUT_W = 1;
`else
    localparam MUT_W = 0;
`endif
`ifdef RINGS_MUTATE_FIR_ROUND
    localparam MUT_R = 1;
`else
    localparam MUT_R = 0;
`endif
    localparam K = HB_COUNT;
    localparam FW = TS_FRAC_BITS > 0 ? TS_FRAC_BITS : 1;

    reg [GAIN_BITS-1:0] gain;
    reg [63:0] counter_t0;
    always @(posedge clk)
        if (cfg_we && cfg_addr == 16'h0003) gain <= cfg_data[GAIN_BITS-1:0];
    always @(posedge clk)
        if (cfg_we && cfg_addr == 16'h0004) counter_t0 <= cfg_data;

    // 1: decoder (latency 1)
    rings_decoder #(ADC_BITS, ADC_OFFSET, ADC_VLBI2, LEVEL_BITS, VLBI2_TABLE) dec (
        clk, rst, adc_valid, adc_i, adc_q, levels_valid, levels_i, levels_q);

    // 2: NCO (latency 2)
    rings_nco #(ACC_BITS, LUT_ADDR_BITS, LUT_AMP_BITS, UPDATE_SAMPLES, SCHED_ADDR_BITS,
                MUT_W) nco (
        clk, rst, adc_valid, cfg_we, cfg_addr, cfg_data, lo_valid, lo_cos, lo_sin);

    // 3: mixer, y = x (cos - j sin), exact (latency 3)
    reg signed [LEVEL_BITS-1:0] xi, xq;
    always @(posedge clk) begin
        xi <= levels_i;
        xq <= levels_q;
    end
    always @(posedge clk) begin
        if (rst) begin
            mixer_valid <= 1'b0;
        end else begin
            mixer_valid <= lo_valid;
            if (lo_valid) begin
                mixer_i <= xi * lo_cos + xq * lo_sin;
                mixer_q <= xq * lo_cos - xi * lo_sin;
            end
        end
    end

    // 4: CIC
    wire [1:0] cic_clip;
    rings_cic #(MIX_BITS, CIC_ORDER, CIC_RATIO, CIC_DELAY, CIC_REG_BITS, CIC_WIDTHS, CIC_SHIFTS,
                CIC_OUT_SHIFT) cic (
        clk, rst, mixer_valid, mixer_i, mixer_q, cic_valid, cic_i, cic_q, cic_clip);

    // 4a: K half-bands, each decimating by 2; clock budget per output grows by 2 each stage
    wire [K:0] hv;
    wire signed [MIX_BITS-1:0] hi [0:K];
    wire signed [MIX_BITS-1:0] hq [0:K];
    wire [1:0] hb_clip [0:K];
    assign hv[0] = cic_valid;
    assign hi[0] = cic_i;
    assign hq[0] = cic_q;
    assign hb_clip[0] = 2'b00;
    genvar s;
    generate
        for (s = 1; s <= K; s = s + 1) begin : halfband
            rings_halfband #(MIX_BITS, HB_COEF_BITS, HB_TAPS, (HB_LANES >> (8 * (s - 1))) & 8'hff,
                             HB_ACC_BITS, (HB_DEPTH_BITS >> (8 * (s - 1))) & 8'hff) hb (
                clk, rst, cfg_we, cfg_addr, cfg_data, hv[s-1], hi[s-1], hq[s-1],
                hv[s], hi[s], hq[s], hb_clip[s]);
            assign hb_valid[s-1] = hv[s];
            assign hb_i[(s-1)*MIX_BITS +: MIX_BITS] = hi[s];
            assign hb_q[(s-1)*MIX_BITS +: MIX_BITS] = hq[s];
        end
        if (K == 0) begin : no_halfband
            assign hb_valid = 1'b0;
            assign hb_i = 0;
            assign hb_q = 0;
        end
    endgenerate

    // 5: FIR
    wire [1:0] fir_clip;
    rings_decim_fir #(MIX_BITS, FIR_OUT_BITS, FIR_COEF_BITS, FIR_TAPS, FIR_DEC, FIR_LANES,
                      FIR_ACC_BITS, FIR_DEPTH_BITS, 4'h3, MUT_R) fir (
        clk, rst, cfg_we, cfg_addr, cfg_data, hv[K], hi[K], hq[K],
        fir_valid, fir_i, fir_q, fir_clip);

    // 6: requantiser, SAT(RHAZ(f G, GAIN_FRAC_BITS), b) (latency 1)
    localparam PB = FIR_OUT_BITS + GAIN_BITS + 1;
    localparam signed [PB:0] RQ_HALF_M1 = ({{PB{1'b0}}, 1'b1} << (GAIN_FRAC_BITS - 1)) - 1;
    localparam signed [PB:0] RQ_FULL = {{(PB - OUT_BITS + 2){1'b0}}, {(OUT_BITS - 1){1'b1}}};
    wire signed [PB-1:0] prod_i = fir_i * $signed({1'b0, gain});
    wire signed [PB-1:0] prod_q = fir_q * $signed({1'b0, gain});
    wire signed [PB:0] rnd_i = (prod_i + RQ_HALF_M1 + $signed({1'b0, prod_i >= 0}))
                               >>> GAIN_FRAC_BITS;
    wire signed [PB:0] rnd_q = (prod_q + RQ_HALF_M1 + $signed({1'b0, prod_q >= 0}))
                               >>> GAIN_FRAC_BITS;
    wire clip_i = rnd_i > RQ_FULL || rnd_i < -RQ_FULL;
    wire clip_q = rnd_q > RQ_FULL || rnd_q < -RQ_FULL;
    always @(posedge clk) begin
        if (rst) begin
            requant_valid <= 1'b0;
        end else begin
            requant_valid <= fir_valid;
            if (fir_valid) begin
                requant_i <= rnd_i > RQ_FULL ? RQ_FULL : (rnd_i < -RQ_FULL ? -RQ_FULL : rnd_i);
                requant_q <= rnd_q > RQ_FULL ? RQ_FULL : (rnd_q < -RQ_FULL ? -RQ_FULL : rnd_q);
            end
        end
    end

    // saturation counters (components clipped)
    integer t;
    reg [3:0] hb_clips;
    always @(*) begin
        hb_clips = 0;
        for (t = 1; t <= K; t = t + 1)
            hb_clips = hb_clips + hb_clip[t][0] + hb_clip[t][1];
    end
    always @(posedge clk) begin
        if (rst) begin
            cic_saturated <= 0;
            halfband_saturated <= 0;
            fir_saturated <= 0;
            requant_saturated <= 0;
        end else begin
            cic_saturated <= cic_saturated + cic_clip[0] + cic_clip[1];
            halfband_saturated <= halfband_saturated + hb_clips;
            fir_saturated <= fir_saturated + fir_clip[0] + fir_clip[1];
            if (fir_valid)
                requant_saturated <= requant_saturated + clip_i + clip_q;
        end
    end

    // 7: timestamp unit: free-running 64-bit count of ADC samples (counter_t0 at sample 0);
    // a rising 1PPS edge in the clock of ADC sample n latches {counter_t0 + n, pps_frac}
    reg [63:0] count;
    reg pps_d;
    always @(posedge clk) begin
        if (rst) begin
            count <= counter_t0;
            pps_d <= 1'b0;
            latch_valid <= 1'b0;
        end else begin
            if (adc_valid) count <= count + 1'b1;
            pps_d <= pps;
            latch_valid <= pps && !pps_d;
            if (pps && !pps_d) begin
                if (TS_FRAC_BITS > 0) latch <= {count, pps_frac[FW-1:0]};
                else latch <= count;
            end
        end
    end
endmodule
