// RINGS receiver, stage 2: NCO (firmware_model/nco.py) with the open-loop Doppler schedule.
// W-bit phase accumulator, FTW running sum (FTW += F1[i] every U samples, FTW = F0[i+1] at
// each interval boundary, the last F1 kept past the schedule's end), quarter-wave ROM of
// 2^(P-2) + 1 words (the model's table, firmware_model.nco.lut, written by the generator to
// rings_nco_rom.vh, included below).  Sample n uses acc[n], the value before its increment.
// Latency 2 clocks.
// Schedule memory and registers are written through the configuration port (see
// firmware_model/README.md, "RTL port contract"); reset loads acc0 and F0[0].
module rings_nco #(
    parameter ACC_BITS = 32,
    parameter LUT_ADDR_BITS = 10,
    parameter LUT_AMP_BITS = 12,
    parameter UPDATE_SAMPLES = 64,
    parameter SCHED_ADDR_BITS = 6,
    parameter MUTATE_WIDTH = 0          // test only: 1 makes the accumulator one bit narrower
) (
    input  wire                           clk,
    input  wire                           rst,
    input  wire                           in_valid,
    input  wire                           cfg_we,
    input  wire [15:0]                    cfg_addr,
    input  wire [63:0]                    cfg_data,
    output reg                            out_valid,
    output reg  signed [LUT_AMP_BITS-1:0] lo_cos,
    output reg  signed [LUT_AMP_BITS-1:0] lo_sin
);
    localparam W = ACC_BITS - MUTATE_WIDTH;
    localparam P = LUT_ADDR_BITS;
    localparam Q = 1 << (P - 2);                 // quarter wave: entries 0 .. Q
    localparam RB = UPDATE_SAMPLES > 1 ? $clog2(UPDATE_SAMPLES) : 1;
    localparam SD = 1 << SCHED_ADDR_BITS;

    reg [LUT_AMP_BITS-2:0] rom [0:Q];           // magnitudes, peak 2^(A-1) - 1
`include "rings_nco_rom.vh"


    // configuration: acc0, updates per interval (L_s / U), number of intervals, schedule
    reg [ACC_BITS-1:0] cfg_acc0;
    reg [31:0] cfg_nu;
    reg [SCHED_ADDR_BITS:0] cfg_nint;
    reg [ACC_BITS-1:0] f0_mem [0:SD-1];
    reg [ACC_BITS-1:0] f1_mem [0:SD-1];
    always @(posedge clk) begin
        if (cfg_we) begin
            case (cfg_addr[15:12])
                4'h0: begin
                    if (cfg_addr[11:0] == 12'h000) cfg_acc0 <= cfg_data[ACC_BITS-1:0];
                    if (cfg_addr[11:0] == 12'h001) cfg_nu <= cfg_data[31:0];
                    if (cfg_addr[11:0] == 12'h002) cfg_nint <= cfg_data[SCHED_ADDR_BITS:0];
                end
                4'h1: f0_mem[cfg_addr[SCHED_ADDR_BITS-1:0]] <= cfg_data[ACC_BITS-1:0];
                4'h2: f1_mem[cfg_addr[SCHED_ADDR_BITS-1:0]] <= cfg_data[ACC_BITS-1:0];
                default: ;
            endcase
        end
    end

    reg [W-1:0] acc;
    reg [W-1:0] ftw;
    reg [SCHED_ADDR_BITS-1:0] ii;               // interval
    reg [31:0] uu;                              // update within the interval
    reg [RB-1:0] rr;                            // sample within the update
    wire last_interval = ({1'b0, ii} + 1'b1) >= cfg_nint;
    wire [SCHED_ADDR_BITS-1:0] ii_next = ii + 1'b1;

    always @(posedge clk) begin
        if (rst) begin
            acc <= cfg_acc0[W-1:0];
            ftw <= f0_mem[0];
            ii <= 0;
            uu <= 0;
            rr <= 0;
        end else if (in_valid) begin
            acc <= acc + ftw;
            if (rr == UPDATE_SAMPLES - 1) begin
                rr <= 0;
                if (uu + 1 == cfg_nu && !last_interval) begin
                    ftw <= f0_mem[ii_next];
                    ii <= ii_next;
                    uu <= 0;
                end else begin
                    ftw <= ftw + f1_mem[ii];
                    uu <= uu + 1;
                end
            end else begin
                rr <= rr + 1'b1;
            end
        end
    end

    // table address: the top P bits of the accumulator (phase truncation)
    wire [P-1:0] a_sin = acc[W-1 -: P];
    wire [P-1:0] a_cos = a_sin + Q;             // cos[k] = sin[(k + 2^P/4) mod 2^P]
    wire [P-1:0] r_sin = a_sin & (Q - 1);
    wire [P-1:0] r_cos = a_cos & (Q - 1);
    wire [P-1:0] x_sin = a_sin[P-2] ? Q - r_sin : r_sin;   // quadrants 1, 3 mirrored
    wire [P-1:0] x_cos = a_cos[P-2] ? Q - r_cos : r_cos;
    reg [LUT_AMP_BITS-2:0] m_sin, m_cos;
    reg n_sin, n_cos, v1;
    always @(posedge clk) begin
        if (rst) begin
            v1 <= 1'b0;
            out_valid <= 1'b0;
        end else begin
            v1 <= in_valid;
            out_valid <= v1;
        end
        if (in_valid) begin
            m_sin <= rom[x_sin];
            m_cos <= rom[x_cos];
            n_sin <= a_sin[P-1];                 // quadrants 2, 3 negated
            n_cos <= a_cos[P-1];
        end
        if (v1) begin
            lo_sin <= n_sin ? -$signed({1'b0, m_sin}) : $signed({1'b0, m_sin});
            lo_cos <= n_cos ? -$signed({1'b0, m_cos}) : $signed({1'b0, m_cos});
        end
    end
endmodule
