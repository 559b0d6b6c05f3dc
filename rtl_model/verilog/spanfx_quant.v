// spanfx_quant: the output quantiser (contract: rtl_model/quant.h), a register value to an n-bit
// unorm code.
//
//   code = round(v (2^n - 1) / 2^F) clamped to [0, 2^n - 1]
//
// v is a W-bit two's complement register with F fraction bits (the span DDA's accumulator for
// Gouraud and flat pixels, the shader's colour sum for Phong ones). The multiply by 2^n - 1 is a
// shift and a subtract, exact. ROUND: 0 truncate (floor), 1 half up (floor(t + 1/2)), 2 half to
// even. Values whose code falls outside [0, 2^n - 1] saturate, and sat is raised with the code.
//
// Stream: in_valid/in_ready, out_valid/out_ready; one value per clock, latency 1, the whole unit
// stalls while out_valid is high and out_ready low. Registered outputs.
// Parameters (legal range): W 4..62, F 1..W-1, N 2..16, ROUND 0..2.
module spanfx_quant #(
    parameter W = 31,
    parameter F = 24,
    parameter N = 8,
    parameter ROUND = 1
) (
    input  wire         clk,
    input  wire         rst,
    input  wire         in_valid,
    output wire         in_ready,
    input  wire [W-1:0] in_v,
    output reg          out_valid,
    input  wire         out_ready,
    output reg  [N-1:0] out_code,
    output reg          out_sat
);
    localparam TW = W + N + 2;  // v (2^n - 1) and a rounding carry, signed

    wire en = ~out_valid | out_ready;
    assign in_ready = en;

    wire signed [TW-1:0] v = {{(TW - W){in_v[W-1]}}, in_v};
    wire signed [TW-1:0] t = (v <<< N) - v;
    wire signed [TW-1:0] half = {{(TW - 1){1'b0}}, 1'b1} <<< (F - 1);
    wire signed [TW-1:0] q_floor = t >>> F;
    wire signed [TW-1:0] rem = t - (q_floor <<< F);
    wire signed [TW-1:0] q_up = (t + half) >>> F;
    wire                 up_even = (rem > half) | ((rem == half) & q_floor[0]);
    wire signed [TW-1:0] q = ROUND == 0 ? q_floor : ROUND == 1 ? q_up : q_floor + {{(TW - 1){1'b0}}, up_even};
    wire signed [TW-1:0] max_code = ({{(TW - 1){1'b0}}, 1'b1} <<< N) - 1;
    wire                 low = q < 0, high = q > max_code;

    always @(posedge clk) begin
        if (rst) begin
            out_valid <= 1'b0;
        end else if (en) begin
            out_valid <= in_valid;
            out_code  <= low ? {N{1'b0}} : high ? {N{1'b1}} : q[N-1:0];
            out_sat   <= low | high;
        end
    end
endmodule
