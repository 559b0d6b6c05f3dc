// spanfx_norm_front: the normaliser's first stage (contract: rtl_model/normalise.h), combinational.
//
// The span DDA's three registers (WI bits, FN fraction bits) saturate to sQ1.FN; N.N is their
// exact sum of squares, truncated to uQ2.FS and saturating at 4. sat is raised when a register or
// N.N saturated; zero_s when N.N truncates to 0 (the degenerate normal, given the zero vector).
module spanfx_norm_front #(
    parameter WI = 27,
    parameter FN = 20,
    parameter FS = 16
) (
    input  wire [3*WI-1:0]   n,
    output wire [3*(FN+2)-1:0] v,      // the saturated components sQ1.FN
    output wire [FS+1:0]     s,        // N.N, uQ2.FS
    output wire              zero_s,
    output wire              sat
);
    localparam VW = FN + 2;
    localparam QW = 2 * VW + 2;        // a sum of three squares
    wire signed [VW:0] vmax = (1 <<< (FN + 1)) - 1, vmin = -(1 <<< (FN + 1));
    wire [2:0] clipped;
    wire [QW-1:0] sq [0:2];
    genvar i;
    generate
        for (i = 0; i < 3; i = i + 1) begin : comp
            wire signed [WI-1:0] x = n[i*WI +: WI];
            wire hi = x > vmax, lo = x < vmin;
            wire signed [VW-1:0] y = hi ? vmax[VW-1:0] : lo ? vmin[VW-1:0] : x[VW-1:0];
            assign clipped[i] = hi | lo;
            assign v[i*VW +: VW] = y;
            wire signed [QW-1:0] ye = {{(QW - VW){y[VW-1]}}, y};
            assign sq[i] = ye * ye;
        end
    endgenerate
    wire [QW-1:0] sum = sq[0] + sq[1] + sq[2];
    wire [QW-1:0] st = sum >> (2 * FN - FS);
    wire          s_hi = st > {{(QW - FS - 2){1'b0}}, {(FS + 2){1'b1}}};
    assign s = s_hi ? {(FS + 2){1'b1}} : st[FS+1:0];
    assign zero_s = s == 0;
    assign sat = s_hi | (|clipped);
endmodule
