// spanfx_depth: the depth unit's test (contract: rtl_model/depth.h).
//
// A fragment's z accumulator (W-bit two's complement, RF fraction bits, or RF_PHONG when in_phong:
// z rides as the last channel of the primitive's accumulators) is rounded to nearest,
// ties to even, into the buffer format uQ0.B, saturating at 0 and 2^B - 1 (sat raised); the code
// is compared with the buffer's word `old` by FUNC (0 less, 1 lequal, 2 greater, 3 gequal,
// 4 always: pass when z FUNC old). The buffer memory is outside the unit (like the framebuffer):
// it reads `old` and writes z_code where pass is set. A cleared word holds 2^B (less, lequal) or
// -1 (greater, gequal), beyond every code, so that the first fragment passes; old is therefore
// B + 2 bits, two's complement.
//
// Stream: one fragment per clock, latency 1, stalls while out_valid is high and out_ready low.
// Parameters (legal range): W 4..62, RF and RF_PHONG B..W-1, B 8..24, FUNC 0..4.
module spanfx_depth #(
    parameter W = 31,
    parameter RF = 24,
    parameter RF_PHONG = 20,
    parameter B = 20,
    parameter FUNC = 0
) (
    input  wire         clk,
    input  wire         rst,
    input  wire         in_valid,
    output wire         in_ready,
    input  wire [W-1:0] in_z,
    input  wire         in_phong,
    input  wire [B+1:0] in_old,
    output reg          out_valid,
    input  wire         out_ready,
    output reg  [B-1:0] out_z,
    output reg          out_pass,
    output reg          out_sat
);
    localparam TW = W + 2;

    wire en = ~out_valid | out_ready;
    assign in_ready = en;

    wire [5:0]           sh = in_phong ? RF_PHONG - B : RF - B;
    wire signed [TW-1:0] z = {{2{in_z[W-1]}}, in_z};
    wire signed [TW-1:0] q_floor = z >>> sh;
    wire signed [TW-1:0] rem = z - (q_floor <<< sh);
    wire signed [TW-1:0] half = sh > 0 ? ({{(TW - 1){1'b0}}, 1'b1} <<< (sh - 1)) : {TW{1'b0}};
    wire                 up = sh > 0 && ((rem > half) || (rem == half && q_floor[0]));
    wire signed [TW-1:0] q = q_floor + {{(TW - 1){1'b0}}, up};
    wire signed [TW-1:0] top = ({{(TW - 1){1'b0}}, 1'b1} <<< B) - 1;
    wire                 low = q < 0, high = q > top;
    wire signed [B+1:0]  c = low ? {(B + 2){1'b0}} : high ? {2'b00, {B{1'b1}}} : q[B+1:0];
    wire signed [B+1:0]  o = in_old;
    wire pass = FUNC == 0 ? c < o : FUNC == 1 ? c <= o : FUNC == 2 ? c > o : FUNC == 3 ? c >= o : 1'b1;

    always @(posedge clk) begin
        if (rst) begin
            out_valid <= 1'b0;
        end else if (en) begin
            out_valid <= in_valid;
            out_z     <= c[B-1:0];
            out_pass  <= pass;
            out_sat   <= low | high;
        end
    end
endmodule
