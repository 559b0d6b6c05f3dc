// spanfx_norm_exact: the normaliser's exact method (contract: rtl_model/normalise.h, method
// exact): N'_i = N_i / |N| correctly rounded to sQ1.FU, ties to even; the zero vector when N.N
// truncated to uQ2.FS is 0 (the degenerate input).
//
// Integer arithmetic only. For a = |v_i| and T = v_x^2 + v_y^2 + v_z^2 (the saturated registers,
// exact), A = a^2 4^FU: the floor of a 2^FU / sqrt(T) is q0 = isqrt(floor(A / T)); it rounds up
// when 4 A > (2 q0 + 1)^2 T, or on equality when q0 is odd. (The C model computes the same value
// in double precision; the two agree unless the exact quotient lies within 2^-40 of a tie.)
//
// Stream: a pixel per clock, latency 2 (front, then the divide, square root and rounding, one
// stage each), stalls while out_valid is high and out_ready low.
module spanfx_norm_exact #(
    parameter WI = 27,
    parameter FN = 20,
    parameter FS = 16,
    parameter FU = 12
) (
    input  wire              clk,
    input  wire              rst,
    input  wire              in_valid,
    output wire              in_ready,
    input  wire [3*WI-1:0]   in_n,
    output reg               out_valid,
    input  wire              out_ready,
    output reg  [3*(FU+2)-1:0] out_u,
    output wire              out_zero,
    output reg               out_sat
);
    localparam VW = FN + 2, UW = FU + 2;
    localparam AW = 2 * VW + 2 * FU + 2;
    wire en = ~out_valid | out_ready;
    assign in_ready = en;

    wire [3*VW-1:0] v;
    wire [FS+1:0]   s;
    wire            zero_s, sat_f;
    spanfx_norm_front #(.WI(WI), .FN(FN), .FS(FS)) u_front (.n(in_n), .v(v), .s(s), .zero_s(zero_s), .sat(sat_f));

    reg [3*VW-1:0] v1;
    reg            z1, sat1, valid1;
    always @(posedge clk) begin
        if (rst) valid1 <= 1'b0;
        else if (en) begin
            valid1 <= in_valid;
            v1 <= v;
            z1 <= zero_s;
            sat1 <= sat_f;
        end
    end

    function [AW/2:0] isqrt;     // floor(sqrt(x))
        input [AW-1:0] x;
        reg [AW-1:0] rem, root, b;
        integer k;
        begin
            rem = x;
            root = 0;
            b = {{(AW - 1){1'b0}}, 1'b1} << (AW - 2);
            for (k = 0; k < AW / 2; k = k + 1) begin
                if (rem >= root + b) begin
                    rem = rem - (root + b);
                    root = (root >> 1) + b;
                end else begin
                    root = root >> 1;
                end
                b = b >> 2;
            end
            isqrt = root[AW/2:0];
        end
    endfunction

    wire signed [VW-1:0] vx = v1[0 +: VW], vy = v1[VW +: VW], vz = v1[2*VW +: VW];
    wire [AW-1:0] sq = vx * vx + vy * vy + vz * vz;
    wire [3*UW-1:0] u;
    genvar i;
    generate
        for (i = 0; i < 3; i = i + 1) begin : comp
            wire signed [VW-1:0] c = v1[i*VW +: VW];
            wire [VW-1:0]  a = c < 0 ? -c : c;
            wire [AW-1:0]  aa = {{(AW - VW){1'b0}}, a};
            wire [AW-1:0]  big = (aa * aa) << (2 * FU);
            wire [AW-1:0]  quo = sq == 0 ? {AW{1'b0}} : big / sq;
            wire [AW/2:0]  q0 = isqrt(quo);
            wire [AW+3:0]  lhs = {big, 2'b00};
            wire [AW+3:0]  odd = 2 * q0 + 1;
            wire [2*AW+3:0] rhs = odd * odd * sq;
            wire           up = (lhs > rhs) | ((lhs == rhs) & q0[0]);
            wire [AW/2+1:0] mag = q0 + up;
            wire signed [AW/2+2:0] sv = c < 0 ? -$signed({1'b0, mag}) : $signed({1'b0, mag});
            assign u[i*UW +: UW] = z1 ? {UW{1'b0}} : sv[UW-1:0];
        end
    endgenerate

    always @(posedge clk) begin
        if (rst) out_valid <= 1'b0;
        else if (en) begin
            out_valid <= valid1;
            out_u <= u;
            out_sat <= sat1;
        end
    end
    assign out_zero = out_u == 0;
endmodule
