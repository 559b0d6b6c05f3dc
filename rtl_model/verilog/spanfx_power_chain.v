// spanfx_power_chain: x^n by square-and-multiply, least significant bit of n first, as a
// pipeline of NB stages (n < 2^NB), each one bit of n: acc <- acc base when the bit is set, then
// base <- base^2 while bits remain; every product truncated to G fraction bits. Operands are
// uQ1.G (1 = 2^G). Shared by the exact method (G = 62, rounded to F bits after) and repeated
// squaring (G = F) of the specular power unit (rtl_model/power.h).
module spanfx_power_chain #(
    parameter G = 62,
    parameter NB = 12
) (
    input  wire        clk,
    input  wire        en,
    input  wire [G:0]  x,
    input  wire [NB-1:0] n,
    output wire [G:0]  y
);
    wire [(NB+1)*(G+1)-1:0] accs, bases;
    wire [(NB+1)*NB-1:0]    ns;
    assign accs[0 +: G+1] = {1'b1, {G{1'b0}}};
    assign bases[0 +: G+1] = x;
    assign ns[0 +: NB] = n;
    genvar i;
    generate
        for (i = 0; i < NB; i = i + 1) begin : stage
            wire [G:0]      acc = accs[i*(G+1) +: G+1], base = bases[i*(G+1) +: G+1];
            wire [NB-1:0]   m = ns[i*NB +: NB];
            wire [2*G+1:0]  pa = acc * base, pb = base * base;
            reg  [G:0]      acc_q, base_q;
            reg  [NB-1:0]   m_q;
            always @(posedge clk)
                if (en) begin
                    acc_q  <= m[0] ? pa[2*G:G] : acc;
                    base_q <= (m >> 1) != 0 ? pb[2*G:G] : base;
                    m_q    <= m >> 1;
                end
            assign accs[(i+1)*(G+1) +: G+1] = acc_q;
            assign bases[(i+1)*(G+1) +: G+1] = base_q;
            assign ns[(i+1)*NB +: NB] = m_q;
        end
    endgenerate
    assign y = accs[NB*(G+1) +: G+1];
endmodule
