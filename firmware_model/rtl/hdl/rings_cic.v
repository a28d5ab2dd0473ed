// RINGS receiver, stage 4: CIC decimator (firmware_model/cic.py), one component per
// instance of rings_cic_path (I and Q).  Hogenauer structure with the datasheet's pruning:
// register j (integrators 1..N, then combs N+1..2N) is WIDTHS[j] bits wide and its input
// drops SHIFTS[j] LSBs by rounding half up, (v + 2^(s-1)) >>> s; every add wraps to the
// register's width.  Unpruned (cic_prune = 0): every width B = B_in + G, every shift 0.
// Packed parameters: entry j-1 at bits [8*(j-1) +: 8].  Output j is taken after input
// n = jR + R - 1: SAT(RHAZ(v, OUT_SHIFT), B_in).  Integrators are pipelined one clock per
// stage (the cascade within one sample is kept: stage k adds stage k-1's new value), the
// combs likewise at the output rate.  Latency N + N + 2 clocks after the last input.
module rings_cic_path #(
    parameter IN_BITS = 22,
    parameter ORDER = 3,
    parameter RATIO = 8,
    parameter DELAY = 1,
    parameter REG_BITS = 31,
    parameter [16*8-1:0] WIDTHS = 0,
    parameter [16*8-1:0] SHIFTS = 0,
    parameter OUT_SHIFT = 9
) (
    input  wire                      clk,
    input  wire                      rst,
    input  wire                      in_valid,
    input  wire signed [IN_BITS-1:0] x,
    output reg                       out_valid,
    output reg  signed [IN_BITS-1:0] y,
    output reg                       clipped
);
    localparam N = ORDER;
    localparam B = REG_BITS;
    localparam PB = RATIO > 1 ? $clog2(RATIO) : 1;
    localparam signed [IN_BITS:0] FULL = {2'b00, {(IN_BITS - 1){1'b1}}};  // 2^(IN_BITS-1) - 1
    localparam signed [REG_BITS:0] HALF_M1 = OUT_SHIFT == 0 ? 0 :
        ({{REG_BITS{1'b0}}, 1'b1} << (OUT_SHIFT - 1)) - 1;   // 2^(OUT_SHIFT-1) - 1

    wire signed [B-1:0] st [0:2*N];             // stage values, sign-extended to B bits
    wire [2*N:0] en;                            // en[j]: stage j updates this clock
    reg [PB-1:0] phase;
    reg take;                                   // the last integrator holds output j's sum
    assign st[0] = x;                           // sign-extends
    assign en[0] = in_valid;
    assign en[1] = in_valid;

    always @(posedge clk) begin
        if (rst) begin
            phase <= 0;
            take <= 1'b0;
        end else begin
            take <= en[N] && phase == RATIO - 1;
            if (en[N]) phase <= phase == RATIO - 1 ? 0 : phase + 1'b1;
        end
    end

    genvar j;
    generate
        for (j = 1; j <= 2 * N; j = j + 1) begin : stage
            localparam integer WJ = (WIDTHS >> (8 * (j - 1))) & 8'hff;
            localparam integer SJ = (SHIFTS >> (8 * (j - 1))) & 8'hff;
            wire signed [B-1:0] rin;
            if (SJ == 0) begin : exact
                assign rin = st[j-1];
            end else begin : rhu
                localparam signed [B-1:0] HALF = {{(B - 1){1'b0}}, 1'b1} << (SJ - 1);
                assign rin = (st[j-1] + HALF) >>> SJ;
            end
            reg signed [WJ-1:0] r;
            assign st[j] = r;                    // sign-extends
            if (j == N + 1) begin : first_comb
                assign en[j] = take;
            end else if (j > 1) begin : pipe
                reg e;
                always @(posedge clk) e <= rst ? 1'b0 : en[j-1];
                assign en[j] = e;
            end
            if (j <= N) begin : integrator
                always @(posedge clk) begin
                    if (rst) r <= 0;
                    else if (en[j]) r <= r + rin[WJ-1:0];
                end
            end else begin : comb
                reg signed [WJ-1:0] z [0:DELAY-1];
                integer k;
                always @(posedge clk) begin
                    if (rst) begin
                        r <= 0;
                        for (k = 0; k < DELAY; k = k + 1) z[k] <= 0;
                    end else if (en[j]) begin
                        r <= rin[WJ-1:0] - z[DELAY-1];
                        z[0] <= rin[WJ-1:0];
                        for (k = 1; k < DELAY; k = k + 1) z[k] <= z[k-1];
                    end
                end
            end
        end
    endgenerate

    // output: SAT(RHAZ(v, OUT_SHIFT), IN_BITS), one clock after the last comb
    reg last;
    wire signed [B:0] v = st[2*N];
    wire signed [B:0] vr = OUT_SHIFT == 0 ? v : v + HALF_M1 + $signed({1'b0, v >= 0});
    wire signed [B:0] vs = vr >>> OUT_SHIFT;
    always @(posedge clk) begin
        if (rst) begin
            last <= 1'b0;
            out_valid <= 1'b0;
            clipped <= 1'b0;
        end else begin
            last <= en[2*N];
            out_valid <= last;
            if (last) begin
                y <= vs > FULL ? FULL : (vs < -FULL ? -FULL : vs);
                clipped <= vs > FULL || vs < -FULL;
            end else begin
                clipped <= 1'b0;
            end
        end
    end
endmodule

module rings_cic #(
    parameter IN_BITS = 22,
    parameter ORDER = 3,
    parameter RATIO = 8,
    parameter DELAY = 1,
    parameter REG_BITS = 31,
    parameter [16*8-1:0] WIDTHS = 0,
    parameter [16*8-1:0] SHIFTS = 0,
    parameter OUT_SHIFT = 9
) (
    input  wire                      clk,
    input  wire                      rst,
    input  wire                      in_valid,
    input  wire signed [IN_BITS-1:0] in_i,
    input  wire signed [IN_BITS-1:0] in_q,
    output wire                      out_valid,
    output wire signed [IN_BITS-1:0] out_i,
    output wire signed [IN_BITS-1:0] out_q,
    output wire [1:0]                clipped     // components clipped at this output
);
    wire vq;
    rings_cic_path #(IN_BITS, ORDER, RATIO, DELAY, REG_BITS, WIDTHS, SHIFTS, OUT_SHIFT)
        pi (clk, rst, in_valid, in_i, out_valid, out_i, clipped[0]);
    rings_cic_path #(IN_BITS, ORDER, RATIO, DELAY, REG_BITS, WIDTHS, SHIFTS, OUT_SHIFT)
        pq (clk, rst, in_valid, in_q, vq, out_q, clipped[1]);
endmodule
