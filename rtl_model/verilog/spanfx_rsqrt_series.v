// spanfx_rsqrt_series: the normaliser's 1/sqrt(s) by a series about s = 1 (contract:
// rtl_model/normalise.h, methods none, taylor1, taylor2), one clock.
//
// s is uQ2.FS; the result is a mantissa r uQ1.FR with q = FS/2, so that 1/sqrt(s) ~ r 2^-FR:
//   ORDER 0 (none)     r = 1
//   ORDER 1 (taylor1)  r = floor((3 - s) / 2)
//   ORDER 2 (taylor2)  r = 1 - floor(x / 2) + floor(3 x^2 / 8), x = s - 1
// with s first brought to FR fraction bits (truncating), each term floored at FR bits as
// written, and r clamped at 0.
module spanfx_rsqrt_series #(
    parameter FS = 16,
    parameter FR = 16,
    parameter ORDER = 1
) (
    input  wire          clk,
    input  wire          en,
    input  wire [FS+1:0] s,
    output reg  [FR+2:0] r,
    output wire [4:0]    q
);
    localparam XW = FR + 4;          // s at FR bits, signed, with room for 3 - s
    localparam SW = 2 * XW + 2;
    wire signed [XW-1:0] one = {{(XW - 1){1'b0}}, 1'b1} <<< FR;
    wire signed [XW-1:0] s_at = FR >= FS ? ({{(XW - FS - 2){1'b0}}, s} <<< (FR - FS))
                                         : ({{(XW - FS - 2){1'b0}}, s} >>> (FS - FR));
    wire signed [XW-1:0] t1 = (3 * one - s_at) >>> 1;
    wire signed [XW-1:0] x = s_at - one;
    // every operand signed, so that each shift is arithmetic (a floor)
    wire signed [SW-1:0] xx = x, one_w = one, t1_w = t1;
    wire signed [SW-1:0] t2 = one_w - (xx >>> 1) + ((3 * xx * xx) >>> (FR + 3));
    wire signed [SW-1:0] t = ORDER == 0 ? one_w : ORDER == 1 ? t1_w : t2;
    assign q = FS / 2;
    always @(posedge clk)
        if (en) r <= t < 0 ? {(FR + 3){1'b0}} : t[FR+2:0];
endmodule
