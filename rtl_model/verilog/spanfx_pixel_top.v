// spanfx_pixel_top: the per-pixel pipeline of the span engine end to end, on the span inputs the
// edge walker hands over: span DDA -> normaliser(s) -> shader (with its power units) -> output
// quantiser -> depth unit -> framebuffer writes. The units are the ones of this directory; the
// z-buffer memory (outside the chip, like the framebuffer) is modelled here so that the writes
// can be compared with a vector set's pixels.hex.
//
// A span (one input transfer) is its primitive, scanline, first column x0, pixel count, the
// primitive's shading mode (0 flat, 1 Gouraud, 2 Phong) and material, the width w of its
// accumulators and, for each of its NCH channels, the start value and step (span_dda_in.hex):
// colours (NCOL of them: 1 for a grey chip, whose code drives all three outputs) for flat and
// Gouraud, the normal and then L and H of each interpolated light for Phong, and z in the last slot
// (NCH - 1) whatever the mode when the chip has a depth unit (DEPTH). Every pixel passes every stage, whatever its mode, so the
// pipeline keeps the engine's order: its latency is 1 (DDA) + the normaliser's + the shader's +
// 1 (quantiser) + DEPTH (depth unit), and it takes a pixel per clock (LANES = 1). A write leaves
// as out_prim, out_row, out_x and the three codes; with a depth unit only the fragments that
// pass are written. The first pixel of a span leaves the DDA stage the clock after the span is
// taken.
module spanfx_pixel_top #(
    // frame and chip
    parameter FRAME_W = 64,
    parameter FRAME_H = 48,
    parameter NCOL = 3,
    parameter NI = 0,                  // interpolated lights
    parameter DEPTH = 0,
    parameter PHONG = 1,
    // accumulators: colours sQ(CDI).(CDF), normals sQ(NDI).(NDF); W the wider
    parameter W = 31,
    parameter CDF = 24,
    parameter NDF = 20,
    parameter NWI = 27,
    // output quantiser
    parameter OB = 8,
    parameter OROUND = 1,
    // normaliser
    parameter NMETHOD = 6,
    parameter FS = 16, parameter FR = 16, parameter FU = 12, parameter NK = 6, parameter NITER = 1,
    parameter NRND = 2,
    parameter NTABLE = "norm_lut.hex",
    // shader and power
    parameter NL = 1, parameter INTERP = 0, parameter MODEL = 0, parameter PF = 12, parameter CI = 1,
    parameter CF = 12, parameter FO = 16, parameter SRND = 2, parameter MATS = 1, parameter PMETHOD = 2,
    parameter PK = 8, parameter NB = 12, parameter SPEC = 1,
    // depth unit
    parameter DB = 20, parameter DFUNC = 0
) (
    input  wire                  clk,
    input  wire                  rst,
    // shader configuration (spanfx_shader)
    input  wire                  mat_we,
    input  wire [15:0]           mat_addr,
    input  wire [19:0]           mat_data,
    input  wire                  light_we,
    input  wire [4:0]            light_addr,
    input  wire [FU+1:0]         light_data,
    input  wire                  tbl_we,
    input  wire [7:0]            tbl_bank,
    input  wire [PK:0]           tbl_addr,
    input  wire [PF:0]           tbl_data,
    // spans
    input  wire                  in_valid,
    output wire                  in_ready,
    input  wire [23:0]           in_prim,
    input  wire [15:0]           in_row,
    input  wire [15:0]           in_x0,
    input  wire [15:0]           in_count,
    input  wire [1:0]            in_mode,
    input  wire [15:0]           in_mat,
    input  wire [6:0]            in_w,
    input  wire [NCH*W-1:0]      in_start,
    input  wire [NCH*W-1:0]      in_step,
    // framebuffer writes
    output wire                  out_valid,
    input  wire                  out_ready,
    output wire [23:0]           out_prim,
    output wire [15:0]           out_row,
    output wire [15:0]           out_x,
    output wire [OB-1:0]         out_r,
    output wire [OB-1:0]         out_g,
    output wire [OB-1:0]         out_b
);
    localparam NCH = ((PHONG && 3 + 6 * NI > NCOL) ? 3 + 6 * NI : NCOL) + DEPTH;
    localparam NV = PHONG ? 1 + 2 * NI : 0;             // normalisers
    localparam UW = FU + 2, OW = FO + 3;
    localparam LN = PHONG ? (NMETHOD == 0 ? 2 : NMETHOD == 6 ? 3 + NITER : 3) : 0;
    localparam LP = !SPEC ? 0 : PMETHOD == 0 ? NB + 1 : PMETHOD == 3 ? NB : PMETHOD == 1 ? 1 : 2;
    localparam LS = PHONG ? 2 + LP : 0;
    localparam LM = LN + LS;                            // between the DDA and the quantiser
    localparam LT = 1 + LM + 1 + DEPTH;                 // the whole pipeline

    // one global enable: every stage steps together (the units are given in_valid high and
    // out_ready = en, so their own pipelines keep this one's timing)
    reg [LT-1:0] vq;
    wire stall = out_valid & ~out_ready;   // a fragment the depth test drops leaves no write
    wire en = ~stall;

    // ---- the span sequencer and the DDAs (the first stage) ----
    // acc and x hold the next pixel of the current span, left the pixels still to give; a new
    // span is taken while the current one gives its last pixel, so spans follow without a bubble
    reg [15:0] left, x, row_s;
    reg [23:0] prim_s;
    reg [1:0]  mode_s;
    reg [15:0] mat_s;
    reg [6:0]  w_s;
    reg [NCH*W-1:0] acc, step;
    wire emit = left != 0;
    assign in_ready = en & (left <= 1);
    wire take = in_valid & in_ready;
    function [W-1:0] wrap_w;
        input [W-1:0] v;
        input [6:0] bits;
        reg [W-1:0] mask;
        begin
            mask = {W{1'b1}} >> (W - bits);
            wrap_w = (v & mask) | ({W{v[bits - 1]}} & ~mask);
        end
    endfunction
    reg [NCH*W-1:0] val1;
    reg [23:0] prim1;
    reg [15:0] row1, x1, mat1;
    reg [1:0]  mode1;
    integer c;
    always @(posedge clk) begin
        if (rst) begin
            left <= 0;
            vq[0] <= 1'b0;
        end else if (en) begin
            vq[0] <= emit;
            if (emit) begin
                for (c = 0; c < NCH; c = c + 1) val1[c*W +: W] <= wrap_w(acc[c*W +: W], w_s);
                prim1 <= prim_s;
                row1 <= row_s;
                x1 <= x;
                mode1 <= mode_s;
                mat1 <= mat_s;
            end
            if (take) begin
                acc <= in_start;
                step <= in_step;
                x <= in_x0;
                left <= in_count;
                prim_s <= in_prim;
                row_s <= in_row;
                mode_s <= in_mode;
                mat_s <= in_mat;
                w_s <= in_w;
            end else if (emit) begin
                for (c = 0; c < NCH; c = c + 1) acc[c*W +: W] <= acc[c*W +: W] + step[c*W +: W];
                x <= x + 1'b1;
                left <= left - 1'b1;
            end
        end
    end

    // ---- the side band of each pixel, from the DDA to the quantiser ----
    localparam O_MAT = 0, O_MODE = 16, O_X = 18, O_ROW = 34, O_PRIM = 50, O_Z = 74, O_COL = 74 + W;
    localparam SB = O_COL + NCOL * W;
    wire [W-1:0] zval = DEPTH ? val1[(NCH-1)*W +: W] : {W{1'b0}};
    wire [SB-1:0] sb1 = {val1[0 +: NCOL*W], zval, prim1, row1, x1, mode1, mat1};
    wire [SB-1:0] sb_m;
    genvar i;
    generate
        if (LM > 0) begin : g_delay
            reg [SB-1:0] d [0:LM-1];
            integer k;
            always @(posedge clk)
                if (en) begin
                    d[0] <= sb1;
                    for (k = 1; k < LM; k = k + 1) d[k] <= d[k - 1];
                end
            assign sb_m = d[LM-1];
            always @(posedge clk)
                if (rst) vq[LM:1] <= 0;
                else if (en) vq[LM:1] <= vq[LM-1:0];
        end else begin : g_nodelay
            assign sb_m = sb1;
        end
    endgenerate

    // ---- Phong: normalisers, then the shader ----
    wire [3*OW-1:0] sum;
    generate
        if (PHONG) begin : g_phong
            wire [NV*3*UW-1:0] u;
            for (i = 0; i < NV; i = i + 1) begin : norm
                wire [3*NWI-1:0] nin = {val1[(3*i+2)*W +: NWI], val1[(3*i+1)*W +: NWI], val1[(3*i)*W +: NWI]};
                wire ir, ov, oz, os;
                spanfx_normalise #(.METHOD(NMETHOD), .WI(NWI), .FN(NDF), .FS(FS), .FR(FR), .FU(FU), .K(NK),
                                   .ITER(NITER), .RND(NRND), .TABLE(NTABLE)) u_n (
                    .clk(clk), .rst(rst), .in_valid(1'b1), .in_ready(ir), .in_n(nin), .out_valid(ov), .out_ready(en),
                    .out_u(u[i*3*UW +: 3*UW]), .out_zero(oz), .out_sat(os));
            end
            // the material beside the normalisers
            reg [15:0] matn [0:LN-1];
            integer k;
            always @(posedge clk)
                if (en) begin
                    matn[0] <= mat1;
                    for (k = 1; k < LN; k = k + 1) matn[k] <= matn[k - 1];
                end
            // L and H of interpolated light t go to the shader's slot of that light (INTERP's bits)
            reg [NL*3*UW-1:0] lv, hv;
            integer t, s;
            always @(*) begin
                lv = 0;
                hv = 0;
                t = 0;
                for (s = 0; s < NL; s = s + 1)
                    if ((INTERP >> s) & 1) begin
                        lv[s*3*UW +: 3*UW] = u[(1 + 2*t)*3*UW +: 3*UW];
                        hv[s*3*UW +: 3*UW] = u[(2 + 2*t)*3*UW +: 3*UW];
                        t = t + 1;
                    end
            end
            wire sir, sov;
            spanfx_shader #(.COLS(NCOL == 1 ? 1 : 3), .NL(NL), .INTERP(INTERP), .MODEL(MODEL), .FU(FU), .PF(PF), .CI(CI), .CF(CF), .FO(FO),
                            .RND(SRND), .MATS(MATS), .POWER_METHOD(PMETHOD), .K(PK), .NB(NB), .SPEC(SPEC)) u_s (
                .clk(clk), .rst(rst), .mat_we(mat_we), .mat_addr(mat_addr), .mat_data(mat_data),
                .light_we(light_we), .light_addr(light_addr), .light_data(light_data), .tbl_we(tbl_we),
                .tbl_bank(tbl_bank), .tbl_addr(tbl_addr), .tbl_data(tbl_data), .in_valid(1'b1), .in_ready(sir),
                .in_n(u[0 +: 3*UW]), .in_mat(matn[LN-1]), .in_l(lv), .in_h(hv), .out_valid(sov),
                .out_ready(en), .out_c(sum));
        end else begin : g_gouraud
            assign sum = 0;
        end
    endgenerate

    // ---- the output quantiser: the colour accumulators, or the shader's sums ----
    wire [NCOL*W-1:0] col_m = sb_m[O_COL +: NCOL*W];
    wire [1:0] mode_m = sb_m[O_MODE +: 2];
    reg  [3*OB-1:0] code_q;
    reg  [SB-1:0]   sb_q;
    generate
        for (i = 0; i < 3; i = i + 1) begin : q
            wire [W-1:0] gv = col_m[(NCOL == 3 ? i : 0)*W +: W];
            wire [OW-1:0] pv = sum[(NCOL == 3 ? i : 0)*OW +: OW];
            wire ir_g, ov_g, sat_g, ir_p, ov_p, sat_p;
            wire [OB-1:0] cg, cp;
            spanfx_quant #(.W(W), .F(CDF), .N(OB), .ROUND(OROUND)) u_qg (
                .clk(clk), .rst(rst), .in_valid(1'b1), .in_ready(ir_g), .in_v(gv), .out_valid(ov_g),
                .out_ready(en), .out_code(cg), .out_sat(sat_g));
            spanfx_quant #(.W(OW), .F(FO), .N(OB), .ROUND(OROUND)) u_qp (
                .clk(clk), .rst(rst), .in_valid(1'b1), .in_ready(ir_p), .in_v(pv), .out_valid(ov_p),
                .out_ready(en), .out_code(cp), .out_sat(sat_p));
            reg phong_q;
            always @(posedge clk) if (en) phong_q <= mode_m == 2;
            always @(*) code_q[i*OB +: OB] = phong_q ? cp : cg;
        end
    endgenerate
    always @(posedge clk) begin
        if (rst) vq[LM+1] <= 1'b0;
        else if (en) begin
            vq[LM+1] <= vq[LM];
            sb_q <= sb_m;
        end
    end

    // ---- the depth unit and its buffer ----
    generate
        if (DEPTH) begin : g_depth
            reg [DB+1:0] zbuf [0:FRAME_W*FRAME_H-1];
            integer p;
            initial
                for (p = 0; p < FRAME_W * FRAME_H; p = p + 1)
                    zbuf[p] = DFUNC == 2 || DFUNC == 3 ? {(DB + 2){1'b1}} : ({{(DB + 1){1'b0}}, 1'b1} << DB);
            wire [31:0]  addr = sb_q[O_ROW +: 16] * FRAME_W + sb_q[O_X +: 16];
            reg  [31:0]  addr_d;
            reg  [SB-1:0] sb_d;
            reg  [3*OB-1:0] code_d;
            wire         ir, ov, pass, sat;
            wire [DB-1:0] zc;
            // the fragment ahead writes its code as it leaves: a fragment on the same pixel right
            // behind it reads that code
            wire         ahead = vq[LT-1] & pass & (addr_d == addr);
            wire [DB+1:0] old = ahead ? {2'b00, zc} : zbuf[addr];
            spanfx_depth #(.W(W), .RF(CDF), .RF_PHONG(NDF), .B(DB), .FUNC(DFUNC)) u_d (
                .clk(clk), .rst(rst), .in_valid(1'b1), .in_ready(ir), .in_z(sb_q[O_Z +: W]),
                .in_phong(sb_q[O_MODE +: 2] == 2), .in_old(old), .out_valid(ov), .out_ready(en), .out_z(zc),
                .out_pass(pass), .out_sat(sat));
            always @(posedge clk)
                if (en) begin
                    addr_d <= addr;
                    sb_d <= sb_q;
                    code_d <= code_q;
                end
            always @(posedge clk)
                if (en && vq[LT-1] && pass) zbuf[addr_d] <= {2'b00, zc};
            always @(posedge clk)
                if (rst) vq[LT-1] <= 1'b0;
                else if (en) vq[LT-1] <= vq[LT-2];
            assign out_valid = vq[LT-1] & pass;
            assign out_prim = sb_d[O_PRIM +: 24];
            assign out_row = sb_d[O_ROW +: 16];
            assign out_x = sb_d[O_X +: 16];
            assign {out_b, out_g, out_r} = code_d;
        end else begin : g_nodepth
            assign out_valid = vq[LT-1];
            assign out_prim = sb_q[O_PRIM +: 24];
            assign out_row = sb_q[O_ROW +: 16];
            assign out_x = sb_q[O_X +: 16];
            assign {out_b, out_g, out_r} = code_q;
        end
    endgenerate
endmodule
