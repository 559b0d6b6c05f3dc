// spanfx_normalise: the normaliser of the Phong path (contract: rtl_model/normalise.h):
// N' = N / |N| without a square root or a divide, by METHOD:
//   0 exact (spanfx_norm_exact), 1 none, 2 taylor1, 3 taylor2 (spanfx_rsqrt_series),
//   4 lut, 5 lut_lerp (spanfx_rsqrt_lut), 6 lut_nr (spanfx_rsqrt_nr)
// Input: the span DDA's three normal registers (WI bits, FN fraction bits); output the unit
// vector sQ1.FU, out_zero when all three components are 0 (the degenerate input gives the zero
// vector), out_sat when a register, N.N or an output component saturated.
//
// Stream: a pixel per clock; latency 2 for exact, 3 for none, taylor1, taylor2, lut, lut_lerp,
// 3 + ITER for lut_nr (front, 1/sqrt, scaling; one stage per Newton step); the whole unit stalls
// while out_valid is high and out_ready low.
// Parameters (legal range, from the design point: normal_dda_* for WI and FN, norm_* for the
// rest): FS even 8..24, FR 8..24, FU 6..16, K 2..12, ITER 0..3, RND 0..2, TABLE a $readmemh file
// of the method's table.
module spanfx_normalise #(
    parameter METHOD = 6,
    parameter WI = 27,
    parameter FN = 20,
    parameter FS = 16,
    parameter FR = 16,
    parameter FU = 12,
    parameter K = 6,
    parameter ITER = 1,
    parameter RND = 2,
    parameter TABLE = "norm_lut.hex"
) (
    input  wire                clk,
    input  wire                rst,
    input  wire                in_valid,
    output wire                in_ready,
    input  wire [3*WI-1:0]     in_n,
    output wire                out_valid,
    input  wire                out_ready,
    output wire [3*(FU+2)-1:0] out_u,
    output wire                out_zero,
    output wire                out_sat
);
    generate
        if (METHOD == 0) begin : exact
            spanfx_norm_exact #(.WI(WI), .FN(FN), .FS(FS), .FU(FU)) u (
                .clk(clk), .rst(rst), .in_valid(in_valid), .in_ready(in_ready), .in_n(in_n),
                .out_valid(out_valid), .out_ready(out_ready), .out_u(out_u), .out_zero(out_zero), .out_sat(out_sat));
        end else begin : approx
            localparam VW = FN + 2;
            localparam LR = METHOD == 6 ? 1 + ITER : 1;
            localparam QMIN = METHOD >= 4 ? 1 : FS / 2;
            reg valid_q;
            wire en = ~valid_q | out_ready;
            assign in_ready = en;
            assign out_valid = valid_q;

            wire [3*VW-1:0] v;
            wire [FS+1:0]   s;
            wire            zs, satf;
            spanfx_norm_front #(.WI(WI), .FN(FN), .FS(FS)) u_front (.n(in_n), .v(v), .s(s), .zero_s(zs), .sat(satf));
            reg [3*VW-1:0] v1;
            reg [FS+1:0]   s1;
            reg            z1, sat1, valid1;
            always @(posedge clk) begin
                if (rst) valid1 <= 1'b0;
                else if (en) begin
                    valid1 <= in_valid;
                    v1 <= v;
                    s1 <= zs ? {{(FS + 1){1'b0}}, 1'b1} : s;  // a degenerate pixel's root is not used
                    z1 <= zs;
                    sat1 <= satf;
                end
            end

            wire [FR+2:0] r;
            wire [4:0]    q;
            if (METHOD <= 3) begin : series
                spanfx_rsqrt_series #(.FS(FS), .FR(FR), .ORDER(METHOD - 1)) u_r (.clk(clk), .en(en), .s(s1), .r(r), .q(q));
            end else if (METHOD <= 5) begin : lut
                spanfx_rsqrt_lut #(.FS(FS), .FR(FR), .K(K), .LERP(METHOD - 4), .TABLE(TABLE)) u_r (
                    .clk(clk), .en(en), .s(s1), .r(r), .q(q));
            end else begin : nr
                spanfx_rsqrt_nr #(.FS(FS), .FR(FR), .K(K), .ITER(ITER), .TABLE(TABLE)) u_r (
                    .clk(clk), .en(en), .s(s1), .r(r), .q(q));
            end

            // the vector, its flags and valid alongside the root's LR stages
            reg [3*VW-1:0] vd [0:LR-1];
            reg [LR-1:0]   zd, satd, vald;
            integer k;
            always @(posedge clk) begin
                if (rst) vald <= {LR{1'b0}};
                else if (en) begin
                    vd[0] <= v1;
                    zd[0] <= z1;
                    satd[0] <= sat1;
                    vald[0] <= valid1;
                    for (k = 1; k < LR; k = k + 1) begin
                        vd[k] <= vd[k - 1];
                        zd[k] <= zd[k - 1];
                        satd[k] <= satd[k - 1];
                        vald[k] <= vald[k - 1];
                    end
                end
            end

            wire [3*(FU+2)-1:0] u;
            wire                zo, sats;
            spanfx_norm_scale #(.FN(FN), .FS(FS), .FR(FR), .FU(FU), .RW(FR + 3), .QW(5), .QMIN(QMIN), .RND(RND)) u_scale (
                .v(vd[LR-1]), .r(r), .q(q), .zero_s(zd[LR-1]), .u(u), .zero(zo), .sat(sats));
            reg [3*(FU+2)-1:0] u_q;
            reg                sat_q;
            always @(posedge clk) begin
                if (rst) valid_q <= 1'b0;
                else if (en) begin
                    valid_q <= vald[LR-1];
                    u_q <= u;
                    sat_q <= satd[LR-1] | sats;
                end
            end
            assign out_u = u_q;
            assign out_zero = u_q == 0;
            assign out_sat = sat_q;
        end
    endgenerate
endmodule
