// spanfx_shader: the per-pixel shader of the Phong path (contract: rtl_model/shader.h), with a
// specular power unit (spanfx_power) per light.
//
// For the unit normal N' (sQ1.FU) and each light k of NL, with L_k, H_k its unit vectors (frame
// constants in registers, or per pixel for a light whose bit of INTERP is set):
//   d_k = max(0, N'.L_k)                  narrowed to uQ1.PF with RND, saturating at 1
//   x_k = max(0, N'.H_k)          (Blinn)  or max(0, 2 (N'.L_k) N'_z - L_kz) (Phong, MODEL 1), the same
//   c   = A + sum_k D_k d_k + [N'.L_k > 0] S_k x_k^n
// Dot products are exact (2 FU fraction bits, 3 FU for R.V); a narrowing from more than PF bits
// rounds with RND (0 trunc, 1 half up, 2 half even, on the two's complement value), from fewer
// scales up exactly. The sum is exact at CF + PF bits, then narrowed to sQ2.FO with RND,
// saturating. The material of each pixel (in_mat) selects the colours A, D_k, S_k (uQ(CI).CF,
// premultiplied by the lights) and the power unit's table bank; its shininess feeds the power
// chain methods.
//
// Configuration before the stream, a register per clock: mat_we writes word mat_addr of the
// material table (material m, word w at m * (4 + 6 NL) + w: 0..2 A, 3 + 6k + c D_k, 6 + 6k + c S_k,
// 3 + 6 NL the shininess); light_we writes light_addr = 6k + i (L_k x, y, z, then H_k); tbl_*
// fill the power tables as in spanfx_power (every light's unit takes the same write).
//
// Stream: a pixel per clock, latency 2 + the power unit's latency (dot products and clamps, the
// power units, the sums; without SPEC no power unit and no specular term), stalls while out_valid
// is high and out_ready low.
module spanfx_shader #(
    parameter NL = 1,
    parameter INTERP = 0,
    parameter MODEL = 0,
    parameter FU = 12,
    parameter PF = 12,
    parameter CI = 1,
    parameter CF = 12,
    parameter FO = 16,
    parameter RND = 2,
    parameter MATS = 1,
    parameter POWER_METHOD = 2,
    parameter K = 8,
    parameter NB = 12,
    parameter SPEC = 1,                // the power unit is present (a material has a specular colour)
    parameter COLS = 3                 // colour channels computed: 1 on a grey chip (every colour grey),
                                       // whose channel 0 drives all three outputs
) (
    input  wire                 clk,
    input  wire                 rst,
    input  wire                 mat_we,
    input  wire [15:0]          mat_addr,
    input  wire [19:0]          mat_data,
    input  wire                 light_we,
    input  wire [4:0]           light_addr,
    input  wire [FU+1:0]        light_data,
    input  wire                 tbl_we,
    input  wire [7:0]           tbl_bank,
    input  wire [K:0]           tbl_addr,
    input  wire [PF:0]          tbl_data,
    input  wire                 in_valid,
    output wire                 in_ready,
    input  wire [3*(FU+2)-1:0]  in_n,
    input  wire [15:0]          in_mat,
    input  wire [NL*3*(FU+2)-1:0] in_l,
    input  wire [NL*3*(FU+2)-1:0] in_h,
    output wire                 out_valid,
    input  wire                 out_ready,
    output wire [3*(FO+3)-1:0]  out_c
);
    localparam UW = FU + 2, CW = CI + CF, OW = FO + 3;
    localparam WORDS = 4 + 6 * NL;
    localparam LP = !SPEC ? 0 : POWER_METHOD == 0 ? NB + 1 : POWER_METHOD == 3 ? NB : POWER_METHOD == 1 ? 1 : 2;
    localparam DW = 3 * UW + 4;            // a dot product at 2 FU fraction bits, signed
    localparam RW = 4 * UW + 8;            // R.V at 3 FU fraction bits, signed
    localparam SUMW = CW + PF + 8;         // the colour sum, exact

    reg [CW-1:0]  mat [0:MATS*WORDS-1];
    reg [UW-1:0]  lreg [0:6*NL-1];
    always @(posedge clk) begin
        if (mat_we) mat[mat_addr] <= mat_data[CW-1:0];
        if (light_we) lreg[light_addr] <= light_data;
    end
    // the shininess is wider than a colour: its own registers
    reg [NB-1:0]  shin [0:MATS-1];
    always @(posedge clk) if (mat_we && mat_addr % WORDS == WORDS - 1) shin[mat_addr / WORDS] <= mat_data[NB-1:0];

    // the whole pipeline moves together: its last stage's valid and the downstream ready
    reg [LP+1:0] vq;
    wire en = ~vq[LP+1] | out_ready;
    assign in_ready = en;
    assign out_valid = vq[LP+1];
    always @(posedge clk)
        if (rst) vq <= 0;
        else if (en) vq <= {vq[LP:0], in_valid};

    // max(0, v) at PF bits from v with FR fraction bits, rounded with RND (a floor shift of a
    // biased value), not yet clamped at 1
    function signed [RW-1:0] pos_part;
        input signed [RW-1:0] v;
        input integer fr;
        reg signed [RW-1:0] half, one_, t;
        integer sh;
        begin
            if (v <= 0) pos_part = 0;
            else if (fr <= PF) pos_part = v <<< (PF - fr);
            else begin
                sh = fr - PF;
                one_ = 1;
                half = one_ <<< (sh - 1);
                t = RND == 0 ? v : RND == 1 ? v + half : v + half - one_ + ((v >>> sh) & one_);
                pos_part = t >>> sh;
            end
        end
    endfunction

    wire signed [UW-1:0] nx = in_n[0 +: UW], ny = in_n[UW +: UW], nz = in_n[2*UW +: UW];
    wire signed [RW-1:0] one = 1 <<< PF;
    // stage 1: per light the dot products, their clamps and the lit flag
    reg  [PF:0]  d1 [0:NL-1];
    reg  [PF:0]  x1 [0:NL-1];
    reg          lit1 [0:NL-1];
    reg  [15:0]  mat1;
    genvar k;
    generate
        for (k = 0; k < NL; k = k + 1) begin : light
            wire signed [UW-1:0] lx = (INTERP >> k) & 1 ? in_l[(3*k)*UW +: UW] : lreg[6*k];
            wire signed [UW-1:0] ly = (INTERP >> k) & 1 ? in_l[(3*k+1)*UW +: UW] : lreg[6*k+1];
            wire signed [UW-1:0] lz = (INTERP >> k) & 1 ? in_l[(3*k+2)*UW +: UW] : lreg[6*k+2];
            wire signed [UW-1:0] hx = (INTERP >> k) & 1 ? in_h[(3*k)*UW +: UW] : lreg[6*k+3];
            wire signed [UW-1:0] hy = (INTERP >> k) & 1 ? in_h[(3*k+1)*UW +: UW] : lreg[6*k+4];
            wire signed [UW-1:0] hz = (INTERP >> k) & 1 ? in_h[(3*k+2)*UW +: UW] : lreg[6*k+5];
            wire signed [DW-1:0] nl = nx * lx + ny * ly + nz * lz;
            wire signed [DW-1:0] nh = nx * hx + ny * hy + nz * hz;
            wire signed [RW-1:0] nl_w = nl, nh_w = nh, nz_w = nz, lz_w = lz;
            wire signed [RW-1:0] rv = 2 * nl_w * nz_w - (lz_w <<< (2 * FU));
            wire signed [RW-1:0] dp = pos_part(nl_w, 2 * FU);
            wire signed [RW-1:0] xp = MODEL == 1 ? pos_part(rv, 3 * FU) : pos_part(nh_w, 2 * FU);
            always @(posedge clk)
                if (en) begin
                    d1[k] <= dp > one ? one[PF:0] : dp[PF:0];
                    x1[k] <= xp > one ? one[PF:0] : xp[PF:0];
                    lit1[k] <= nl > 0;
                end
        end
    endgenerate
    always @(posedge clk) if (en) mat1 <= in_mat;

    // the power units, stepping with the pipeline (their own valid held high); d, the lit flag
    // and the material alongside them
    localparam LD = LP > 0 ? LP : 1;
    wire [PF:0] y [0:NL-1];
    reg  [PF:0] dd [0:LD-1][0:NL-1];
    reg  [NL-1:0] litd [0:LD-1];
    reg  [15:0] matd [0:LD-1];
    integer s, j;
    generate
        for (k = 0; k < NL; k = k + 1) begin : pw
            if (SPEC) begin : g_pow
                wire ir, ov;
                spanfx_power #(.METHOD(POWER_METHOD), .F(PF), .K(K), .NB(NB), .BANKS(MATS)) u_pow (
                    .clk(clk), .rst(rst), .tbl_we(tbl_we), .tbl_bank(tbl_bank), .tbl_addr(tbl_addr),
                    .tbl_data(tbl_data), .in_valid(1'b1), .in_ready(ir), .in_x(x1[k]), .in_n(shin[mat1]),
                    .in_bank(mat1[7:0]), .out_valid(ov), .out_ready(en), .out_y(y[k]));
            end else begin : g_nopow
                assign y[k] = 0;
            end
        end
    endgenerate
    // d, the lit flag and the material beside the power units (with none, straight on)
    always @(posedge clk)
        if (en && LP > 0) begin
            for (j = 0; j < NL; j = j + 1) begin
                dd[0][j] <= d1[j];
                litd[0][j] <= lit1[j];
            end
            matd[0] <= mat1;
            for (s = 1; s < LP; s = s + 1) begin
                for (j = 0; j < NL; j = j + 1) dd[s][j] <= dd[s-1][j];
                litd[s] <= litd[s-1];
                matd[s] <= matd[s-1];
            end
        end
    wire [15:0] mat_sum = LP > 0 ? matd[LD-1] : mat1;
    wire [PF:0] d_s [0:NL-1];
    wire        lit_s [0:NL-1];
    generate
        for (k = 0; k < NL; k = k + 1) begin : side
            assign d_s[k] = LP > 0 ? dd[LD-1][k] : d1[k];
            assign lit_s[k] = LP > 0 ? litd[LD-1][k] : lit1[k];
        end
    endgenerate

    // the sums, narrowed to sQ2.FO
    localparam SH = CF + PF - FO;
    reg [COLS*OW-1:0] c_q;
    generate
        genvar c;
        for (c = 0; c < COLS; c = c + 1) begin : chan
            wire [15:0] m = mat_sum;
            reg signed [SUMW-1:0] acc;
            integer t;
            always @(*) begin
                acc = $signed({1'b0, mat[m * WORDS + c]}) <<< PF;
                for (t = 0; t < NL; t = t + 1)
                    acc = acc + $signed({1'b0, mat[m * WORDS + 3 + 6 * t + c]}) * $signed({1'b0, d_s[t]})
                              + (lit_s[t] ? $signed({1'b0, mat[m * WORDS + 6 + 6 * t + c]}) * $signed({1'b0, y[t]})
                                           : 0);
            end
            wire signed [SUMW+20:0] a_w = acc;
            wire signed [SUMW+20:0] half = SH > 0 ? (1 <<< (SH - 1)) : 0;
            wire signed [SUMW+20:0] one_ = 1;
            wire signed [SUMW+20:0] r = SH <= 0 ? a_w <<< (-SH)
                                       : (RND == 0 ? a_w : RND == 1 ? a_w + half : a_w + half - one_ + ((a_w >>> SH) & one_)) >>> SH;
            wire signed [SUMW+20:0] hi = (1 <<< (FO + 2)) - 1, lo = -(1 <<< (FO + 2));
            wire signed [OW-1:0]  v = r > hi ? hi[OW-1:0] : r < lo ? lo[OW-1:0] : r[OW-1:0];
            always @(posedge clk) if (en) c_q[c*OW +: OW] <= v;
        end
    endgenerate
    assign out_c = COLS == 1 ? {3{c_q[0 +: OW]}} : c_q;
endmodule
