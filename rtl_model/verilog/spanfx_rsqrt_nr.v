// spanfx_rsqrt_nr: the normaliser's 1/sqrt(s) by a table seed and ITER Newton-Raphson steps
// (contract: rtl_model/normalise.h, method lut_nr), 1 + ITER clocks, a pixel per clock.
//
// The seed is the lut method's midpoint table (spanfx_rsqrt_lut); with m as uQ0.G, G = FR + 2,
// M = floor(s 2^G / 4^q), each step is y <- floor(y floor(3 - floor(M floor(y^2 / 2^FR) / 2^G))
// / 2^(FR+1)) at FR fraction bits, the difference clamped at 0.
module spanfx_rsqrt_nr #(
    parameter FS = 16,
    parameter FR = 16,
    parameter K = 6,
    parameter ITER = 1,
    parameter TABLE = "norm_lut.hex"
) (
    input  wire          clk,
    input  wire          en,
    input  wire [FS+1:0] s,
    output wire [FR+2:0] r,
    output wire [4:0]    q
);
    localparam G = FR + 2;
    wire [FR+2:0] seed;
    wire [4:0]    q0;
    spanfx_rsqrt_lut #(.FS(FS), .FR(FR), .K(K), .LERP(0), .TABLE(TABLE)) u_seed (
        .clk(clk), .en(en), .s(s), .r(seed), .q(q0));
    // M of the seed's input, one clock like the seed
    reg [G-1:0] m0;
    function [4:0] half_len;
        input [FS+1:0] x;
        integer b, n;
        begin
            n = 0;
            for (b = 0; b < FS + 2; b = b + 1) if (x[b]) n = b + 1;
            half_len = (n + 1) / 2;
        end
    endfunction
    wire [FS+G+1:0] mw = ({{G{1'b0}}, s} << G) >> (2 * half_len(s));
    always @(posedge clk) if (en) m0 <= mw[G-1:0];

    localparam YW = FR + 3;
    wire [(ITER+1)*YW-1:0] ys;
    wire [(ITER+1)*G-1:0]  ms;
    wire [(ITER+1)*5-1:0]  qs;
    assign ys[0 +: YW] = seed;
    assign ms[0 +: G] = m0;
    assign qs[0 +: 5] = q0;
    genvar i;
    generate
        for (i = 0; i < ITER; i = i + 1) begin : step
            wire [YW-1:0]     y = ys[i*YW +: YW];
            wire [G-1:0]      mm = ms[i*G +: G];
            wire [2*YW-1:0]   y2 = (y * y) >> FR;
            wire [2*YW+G-1:0] my2 = (mm * y2) >> G;
            wire [FR+3:0]     three = 3 << FR;
            wire [FR+3:0]     tt = my2 >= three ? {(FR + 4){1'b0}} : three - my2[FR+3:0];
            wire [2*YW+1:0]   yn = (y * tt) >> (FR + 1);
            reg  [YW-1:0]     y_q;
            reg  [G-1:0]      m_q;
            reg  [4:0]        q_q;
            always @(posedge clk)
                if (en) begin
                    y_q <= yn[YW-1:0];
                    m_q <= mm;
                    q_q <= qs[i*5 +: 5];
                end
            assign ys[(i+1)*YW +: YW] = y_q;
            assign ms[(i+1)*G +: G] = m_q;
            assign qs[(i+1)*5 +: 5] = q_q;
        end
    endgenerate
    assign r = ys[ITER*YW +: YW];
    assign q = qs[ITER*5 +: 5];
endmodule
