// spanfx_norm_scale: the normaliser's last stage (contract: rtl_model/normalise.h), combinational.
//
// N'_i = N_i r with r = R 2^-FR 2^(FS/2 - q): v_i R shifted right by FN + FR - FU - FS/2 + q with
// rounding RND (0 trunc, 1 half up, 2 half to even, all on the two's complement value), then
// saturated to sQ1.FU (sat). The factor is taken UP bits higher and the shift UP bits longer,
// exactly, so that every shift is at least one bit (UP = 1 - (FN + FR - FU - FS/2 + QMIN), or 0).
// A degenerate input (zero_s) gives the zero vector.
module spanfx_norm_scale #(
    parameter FN = 20,
    parameter FS = 16,
    parameter FR = 16,
    parameter FU = 12,
    parameter RW = 20,          // bits of R
    parameter QW = 5,           // bits of q
    parameter QMIN = 1,
    parameter RND = 2
) (
    input  wire [3*(FN+2)-1:0] v,
    input  wire [RW-1:0]       r,
    input  wire [QW-1:0]       q,
    input  wire                zero_s,
    output wire [3*(FU+2)-1:0] u,
    output wire                zero,
    output wire                sat
);
    localparam VW = FN + 2, UW = FU + 2;
    localparam BASE = FN + FR - FU - FS / 2;
    localparam UP = BASE + QMIN >= 1 ? 0 : 1 - (BASE + QMIN);
    localparam PW = VW + RW + UP + 2;
    wire [7:0] sh = BASE + q + UP;
    wire signed [PW-1:0] umax = (1 <<< (FU + 1)) - 1, umin = -(1 <<< (FU + 1));
    wire [2:0] clip;
    genvar i;
    generate
        for (i = 0; i < 3; i = i + 1) begin : comp
            wire signed [PW-1:0] x = {{(PW - VW){v[i*VW + VW - 1]}}, v[i*VW +: VW]};
            wire signed [PW-1:0] rr = {{(PW - RW){1'b0}}, r};
            wire signed [PW-1:0] p = (x * rr) <<< UP;
            wire signed [PW-1:0] half = {{(PW - 1){1'b0}}, 1'b1} <<< (sh - 1);
            wire signed [PW-1:0] one = {{(PW - 1){1'b0}}, 1'b1};
            wire signed [PW-1:0] bias = RND == 0 ? {PW{1'b0}} : RND == 1 ? half :
                                        half - one + ((p >>> sh) & one);
            wire signed [PW-1:0] t = (p + bias) >>> sh;
            wire hi = t > umax, lo = t < umin;
            wire signed [UW-1:0] y = zero_s ? {UW{1'b0}} : hi ? umax[UW-1:0] : lo ? umin[UW-1:0] : t[UW-1:0];
            assign clip[i] = ~zero_s & (hi | lo);
            assign u[i*UW +: UW] = y;
        end
    endgenerate
    assign zero = u == 0;
    assign sat = |clip;
endmodule
