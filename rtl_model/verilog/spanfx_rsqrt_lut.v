// spanfx_rsqrt_lut: the normaliser's 1/sqrt(s) from a table (contract: rtl_model/normalise.h,
// methods lut and lut_lerp), one clock.
//
// s (uQ2.FS, s > 0) is normalised by an even shift, s = m 4^q with m in [1/4, 1) and
// q = ceil(bitlen(s) / 2); the top K bits of m, less 2^(K-2), index a ROM of 3 2^(K-2) entries
// (m < 1/4 never occurs), uQ1.FR:
//   LERP 0 (lut)       r = T[j], T[j] = round(1 / sqrt(midpoint of interval j))
//   LERP 1 (lut_lerp)  T has one entry more, at the intervals' starts, and
//                      r = T[j] + floor((T[j+1] - T[j]) f / 2^b), f the b = 2q - K bits of s
//                      below the index (none when 2q <= K)
// The ROM is read from TABLE ($readmemh, one entry a line: pyharness/rtl.py writes it from this
// definition and checks it against the C model's table).
module spanfx_rsqrt_lut #(
    parameter FS = 16,
    parameter FR = 16,
    parameter K = 6,
    parameter LERP = 0,
    parameter TABLE = "norm_lut.hex"
) (
    input  wire          clk,
    input  wire          en,
    input  wire [FS+1:0] s,
    output reg  [FR+2:0] r,
    output reg  [4:0]    q
);
    localparam ENTRIES = 3 * (1 << (K - 2)) + LERP;
    reg [FR+1:0] rom [0:ENTRIES-1];   // 2^(FR+1) at m = 1/4, the interval start of lut_lerp
    initial $readmemh(TABLE, rom);

    function [4:0] half_len;   // ceil(bitlen(s) / 2)
        input [FS+1:0] x;
        integer b, n;
        begin
            n = 0;
            for (b = 0; b < FS + 2; b = b + 1) if (x[b]) n = b + 1;
            half_len = (n + 1) / 2;
        end
    endfunction

    wire [4:0]       qs = half_len(s);
    wire [FS+K+1:0]  top = ({{K{1'b0}}, s} << K) >> (2 * qs);
    wire [K-1:0]     j = top - (1 << (K - 2));
    wire [5:0]       b = 2 * qs > K ? 2 * qs - K : 0;
    wire [FS+1:0]    f = s & ((1 << b) - 1);
    wire signed [FR+2:0] a = {1'b0, rom[j]};
    wire signed [FR+2:0] c = LERP ? {1'b0, rom[j + 1]} : a;
    wire signed [FR+FS+4:0] d = (c - a) * $signed({1'b0, f});
    wire signed [FR+FS+4:0] t = a + (d >>> b);

    always @(posedge clk)
        if (en) begin
            r <= t[FR+2:0];
            q <= qs;
        end
endmodule
