// RINGS receiver, stages 4a and 5: decimating FIR (firmware_model/fir.py, halfband.py).
// Output k is formed when input j = k*DEC + DEC - 1 arrives: acc = sum_l h[l] x[j - l]
// (inputs before the first are 0), exact in ACC_BITS; y = SAT(RHAZ(acc, COEF_BITS - 1),
// OUT_BITS).  The half-bands are this module with DEC = 2 and their coefficients (the zero
// taps are multiplied like the others: a generic reference, not a minimal one).
// Time-multiplexed: the inputs go to a circular buffer (DEPTH >= TAPS + DEC words, a RAM
// with LANES read ports); after the output's last input LANES multiply-accumulate lanes walk
// the taps, ceil(TAPS / LANES) clocks; the generator chooses LANES so that this ends before
// the next output starts.  Coefficients are written through the configuration port
// (address COEF_BASE + l).  Latency ceil(TAPS / LANES) + 3 clocks after the last input.
module rings_decim_fir #(
    parameter IN_BITS = 22,
    parameter OUT_BITS = 23,
    parameter COEF_BITS = 16,
    parameter TAPS = 31,
    parameter DEC = 2,
    parameter LANES = 1,
    parameter ACC_BITS = 43,
    parameter DEPTH_BITS = 6,
    parameter [3:0] COEF_PAGE = 4'h3,   // configuration address page of the coefficients
    parameter MUTATE_ROUND = 0          // test only: 1 truncates instead of RHAZ
) (
    input  wire                       clk,
    input  wire                       rst,
    input  wire                       cfg_we,
    input  wire [15:0]                cfg_addr,
    input  wire [63:0]                cfg_data,
    input  wire                       in_valid,
    input  wire signed [IN_BITS-1:0]  in_i,
    input  wire signed [IN_BITS-1:0]  in_q,
    output reg                        out_valid,
    output reg  signed [OUT_BITS-1:0] out_i,
    output reg  signed [OUT_BITS-1:0] out_q,
    output reg  [1:0]                 clipped
);
    localparam NC = (TAPS + LANES - 1) / LANES;     // MAC clocks per output
    localparam CB = $clog2(NC + 1);
    localparam DB = DEPTH_BITS;
    localparam PHB = DEC > 1 ? $clog2(DEC) : 1;
    localparam TB = $clog2(TAPS + 1);
    localparam S = COEF_BITS - 1;
    localparam PW = IN_BITS + COEF_BITS;            // one product
    localparam signed [OUT_BITS:0] FULL = {2'b00, {(OUT_BITS - 1){1'b1}}};  // 2^(OUT_BITS-1) - 1
    localparam signed [ACC_BITS:0] HALF_M1 = S == 0 ? 0 :
        ({{ACC_BITS{1'b0}}, 1'b1} << (S - 1)) - 1;   // 2^(S-1) - 1

    reg signed [COEF_BITS-1:0] coef [0:TAPS-1];
    always @(posedge clk)
        if (cfg_we && cfg_addr[15:12] == COEF_PAGE && cfg_addr[11:0] < TAPS)
            coef[cfg_addr[11:0]] <= cfg_data[COEF_BITS-1:0];

    reg signed [IN_BITS-1:0] mem_i [0:(1 << DB) - 1];
    reg signed [IN_BITS-1:0] mem_q [0:(1 << DB) - 1];
    reg [DB-1:0] wp, base;
    reg [TB-1:0] nin, nfill;                        // inputs so far (saturating at TAPS)
    reg [PHB-1:0] phase;
    reg busy;
    reg [CB-1:0] c;

    always @(posedge clk) begin
        if (in_valid) begin
            mem_i[wp] <= in_i;
            mem_q[wp] <= in_q;
        end
    end

    always @(posedge clk) begin
        if (rst) begin
            wp <= 0;
            nin <= 0;
            phase <= 0;
            busy <= 1'b0;
            c <= 0;
            base <= 0;
            nfill <= 0;
        end else begin
            if (in_valid) begin
                wp <= wp + 1'b1;
                if (nin < TAPS) nin <= nin + 1'b1;
                if (phase == DEC - 1) begin
                    phase <= 0;
                    busy <= 1'b1;
                    c <= 0;
                    base <= wp;
                    nfill <= nin < TAPS ? nin + 1'b1 : TAPS;
                end else begin
                    phase <= phase + 1'b1;
                end
            end
            if (busy && !(in_valid && phase == DEC - 1)) begin
                c <= c + 1'b1;
                if (c == NC - 1) busy <= 1'b0;
            end
        end
    end

    // issue (clock t): each lane reads tap l = c*LANES + p; accumulate (t + 1); output (t + 2)
    reg s1, s1_first, s1_last, s2_last;
    reg signed [ACC_BITS-1:0] acc_i, acc_q;
    wire signed [ACC_BITS-1:0] sum_i [0:LANES];
    wire signed [ACC_BITS-1:0] sum_q [0:LANES];
    assign sum_i[0] = 0;
    assign sum_q[0] = 0;
    genvar p;
    generate
        for (p = 0; p < LANES; p = p + 1) begin : lane
            wire [CB+7:0] l = c * LANES + p;
            wire ok = l < nfill;                    // nfill <= TAPS
            wire [DB-1:0] addr = base - l[DB-1:0];
            reg signed [IN_BITS-1:0] xi, xq;
            reg signed [COEF_BITS-1:0] h;
            reg v;
            always @(posedge clk) begin
                xi <= mem_i[addr];
                xq <= mem_q[addr];
                h <= coef[ok ? l[TB-1:0] : 0];
                v <= busy && ok;
            end
            wire signed [PW-1:0] pi = v ? xi * h : 0;
            wire signed [PW-1:0] pq = v ? xq * h : 0;
            assign sum_i[p+1] = sum_i[p] + pi;
            assign sum_q[p+1] = sum_q[p] + pq;
        end
    endgenerate

    function signed [OUT_BITS:0] round_sat;        // SAT(RHAZ(a, S), OUT_BITS), clip flag on top
        input signed [ACC_BITS-1:0] a;
        reg signed [ACC_BITS:0] r;
        reg signed [ACC_BITS:0] t;
        reg clip;
        begin
            if (S == 0 || MUTATE_ROUND)
                r = a;
            else
                r = a + HALF_M1 + $signed({1'b0, a >= 0});
            t = r >>> S;
            clip = t > FULL || t < -FULL;
            round_sat = t > FULL ? FULL : (t < -FULL ? -FULL : t);
            round_sat[OUT_BITS] = clip;
        end
    endfunction

    wire signed [OUT_BITS:0] ri = round_sat(acc_i);
    wire signed [OUT_BITS:0] rq = round_sat(acc_q);
    always @(posedge clk) begin
        if (rst) begin
            s1 <= 1'b0;
            s1_first <= 1'b0;
            s1_last <= 1'b0;
            s2_last <= 1'b0;
            out_valid <= 1'b0;
            clipped <= 2'b00;
        end else begin
            s1 <= busy;
            s1_first <= busy && c == 0;
            s1_last <= busy && c == NC - 1;
            s2_last <= s1_last;
            if (s1) begin
                acc_i <= (s1_first ? 0 : acc_i) + sum_i[LANES];
                acc_q <= (s1_first ? 0 : acc_q) + sum_q[LANES];
            end
            out_valid <= s2_last;
            clipped <= 2'b00;
            if (s2_last) begin
                out_i <= ri[OUT_BITS-1:0];
                out_q <= rq[OUT_BITS-1:0];
                clipped <= {rq[OUT_BITS], ri[OUT_BITS]};
            end
        end
    end
endmodule

// A half-band (stage 4a): rings_decim_fir decimating by 2 with the half-band coefficients
// (configuration page 4); its own module so that the synthesis report names it.
module rings_halfband #(
    parameter BITS = 22,
    parameter COEF_BITS = 18,
    parameter TAPS = 11,
    parameter LANES = 1,
    parameter ACC_BITS = 44,
    parameter DEPTH_BITS = 4
) (
    input  wire                   clk,
    input  wire                   rst,
    input  wire                   cfg_we,
    input  wire [15:0]            cfg_addr,
    input  wire [63:0]            cfg_data,
    input  wire                   in_valid,
    input  wire signed [BITS-1:0] in_i,
    input  wire signed [BITS-1:0] in_q,
    output wire                   out_valid,
    output wire signed [BITS-1:0] out_i,
    output wire signed [BITS-1:0] out_q,
    output wire [1:0]             clipped
);
    rings_decim_fir #(BITS, BITS, COEF_BITS, TAPS, 2, LANES, ACC_BITS, DEPTH_BITS, 4'h4, 0)
        core (clk, rst, cfg_we, cfg_addr, cfg_data, in_valid, in_i, in_q, out_valid, out_i,
              out_q, clipped);
endmodule
