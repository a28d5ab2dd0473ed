// RINGS receiver, stage 1: ADC decoder (firmware_model/adc.py, Adc.decode).
// Codes in, levels Q(a).0 out, one register (latency 1 clock).  Uniform mode: level = 2c + 1;
// vlbi2 (N = 2): the 4-entry table VLBI2_TABLE, entry c + 2 at bits [(c+2)*LEVEL_BITS +: LEVEL_BITS].
// Every width is a parameter generated from firmware_model (firmware_model/rtl/generate.py).
module rings_decoder #(
    parameter ADC_BITS = 1,
    parameter ADC_OFFSET = 0,          // 1: offset-binary codes (c + 2^(N-1))
    parameter ADC_VLBI2 = 0,           // 1: the 2-bit VLBI table
    parameter LEVEL_BITS = 2,
    parameter [4*LEVEL_BITS-1:0] VLBI2_TABLE = 0
) (
    input  wire                         clk,
    input  wire                         rst,
    input  wire                         in_valid,
    input  wire        [ADC_BITS-1:0]   code_i,
    input  wire        [ADC_BITS-1:0]   code_q,
    output reg                          out_valid,
    output reg  signed [LEVEL_BITS-1:0] level_i,
    output reg  signed [LEVEL_BITS-1:0] level_q
);
    // two's complement code c (offset binary: the MSB inverted)
    wire [ADC_BITS-1:0] ci = ADC_OFFSET ? (code_i ^ (1'b1 << (ADC_BITS - 1))) : code_i;
    wire [ADC_BITS-1:0] cq = ADC_OFFSET ? (code_q ^ (1'b1 << (ADC_BITS - 1))) : code_q;

    function signed [LEVEL_BITS-1:0] decode;
        input [ADC_BITS-1:0] c;
        reg [1:0] idx;
        begin
            if (ADC_VLBI2) begin
                idx = c[1:0] ^ 2'b10;  // c + 2 for a 2-bit two's complement c
                decode = VLBI2_TABLE[idx * LEVEL_BITS +: LEVEL_BITS];
            end else begin
                decode = {c, 1'b1};  // 2c + 1 in N + 1 bits (LEVEL_BITS = N + 1)
            end
        end
    endfunction

    always @(posedge clk) begin
        if (rst) begin
            out_valid <= 1'b0;
            level_i <= 0;
            level_q <= 0;
        end else begin
            out_valid <= in_valid;
            if (in_valid) begin
                level_i <= decode(ci);
                level_q <= decode(cq);
            end
        end
    end
endmodule
