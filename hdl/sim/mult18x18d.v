// Behavioural model of the Lattice ECP5 sysDSP multiplier MULT18X18D, for simulation only: the
// subset heliovision.hdl.ecp5_multiplier uses (docs/implementation.md). The A and B inputs (signed or
// not, by SIGNEDA/SIGNEDB), their input registers, the pipeline register and the output register,
// each either absent ("NONE") or on CLK0 with the clock enable CEk and synchronous reset RSTk its
// parameters name. Other modes (the C input, SOURCEA/B shift chains, clocks 1-3, asynchronous reset,
// bypass) stop the simulation at time 0 with a message instead of being simulated wrongly.
// Written from Lattice's ECP5 sysDSP usage guide: P = A * B, 36 bits; the sign inputs are not
// registered here (heliovision ties them).
// Lint (docs/lint.md): waived here are the declared ports and parameters outside the modelled subset
// (the C input, clocks 1-3, parameters the subset fixes), the file's name (that of the model, not
// the module's), and the registers' initial 0 beside their reset. Ports outside the subset (the
// shift chains, ROA/ROB/ROC, SIGNEDP) are not declared: a design that connects them fails to build.
/* verilator lint_off UNUSEDSIGNAL */
/* verilator lint_off UNUSEDPARAM */
/* verilator lint_off DECLFILENAME */
/* verilator lint_off PROCASSINIT */
module MULT18X18D #(
    parameter REG_INPUTA_CLK = "NONE", parameter REG_INPUTA_CE = "CE0", parameter REG_INPUTA_RST = "RST0",
    parameter REG_INPUTB_CLK = "NONE", parameter REG_INPUTB_CE = "CE0", parameter REG_INPUTB_RST = "RST0",
    parameter REG_INPUTC_CLK = "NONE",
    parameter REG_PIPELINE_CLK = "NONE", parameter REG_PIPELINE_CE = "CE0", parameter REG_PIPELINE_RST = "RST0",
    parameter REG_OUTPUT_CLK = "NONE", parameter REG_OUTPUT_CE = "CE0", parameter REG_OUTPUT_RST = "RST0",
    parameter GSR = "ENABLED", parameter RESETMODE = "SYNC", parameter MULT_BYPASS = "DISABLED",
    parameter CAS_MATCH_REG = "FALSE", parameter SOURCEB_MODE = "B_SHIFT"
) (
    input  wire A17, A16, A15, A14, A13, A12, A11, A10, A9, A8, A7, A6, A5, A4, A3, A2, A1, A0,
    input  wire B17, B16, B15, B14, B13, B12, B11, B10, B9, B8, B7, B6, B5, B4, B3, B2, B1, B0,
    input  wire C17, C16, C15, C14, C13, C12, C11, C10, C9, C8, C7, C6, C5, C4, C3, C2, C1, C0,
    input  wire SIGNEDA, SIGNEDB, SOURCEA, SOURCEB,
    input  wire CLK3, CLK2, CLK1, CLK0, CE3, CE2, CE1, CE0, RST3, RST2, RST1, RST0,
    output wire P35, P34, P33, P32, P31, P30, P29, P28, P27, P26, P25, P24, P23, P22, P21, P20, P19, P18, P17, P16, P15, P14, P13, P12, P11, P10, P9, P8, P7, P6, P5, P4, P3, P2, P1, P0
);
    wire [3:0] ce = {CE3, CE2, CE1, CE0};
    wire [3:0] rst = {RST3, RST2, RST1, RST0};
    wire [17:0] a = {A17, A16, A15, A14, A13, A12, A11, A10, A9, A8, A7, A6, A5, A4, A3, A2, A1, A0};
    wire [17:0] b = {B17, B16, B15, B14, B13, B12, B11, B10, B9, B8, B7, B6, B5, B4, B3, B2, B1, B0};
    reg  [17:0] a_reg = 18'd0, b_reg = 18'd0;
    reg  [35:0] pipe_reg = 36'd0, out_reg = 36'd0;

    localparam integer CE_A = REG_INPUTA_CE == "CE0" ? 0 : REG_INPUTA_CE == "CE1" ? 1 : REG_INPUTA_CE == "CE2" ? 2 : REG_INPUTA_CE == "CE3" ? 3 : -1;
    localparam integer CE_B = REG_INPUTB_CE == "CE0" ? 0 : REG_INPUTB_CE == "CE1" ? 1 : REG_INPUTB_CE == "CE2" ? 2 : REG_INPUTB_CE == "CE3" ? 3 : -1;
    localparam integer CE_P = REG_PIPELINE_CE == "CE0" ? 0 : REG_PIPELINE_CE == "CE1" ? 1 : REG_PIPELINE_CE == "CE2" ? 2 : REG_PIPELINE_CE == "CE3" ? 3 : -1;
    localparam integer CE_O = REG_OUTPUT_CE == "CE0" ? 0 : REG_OUTPUT_CE == "CE1" ? 1 : REG_OUTPUT_CE == "CE2" ? 2 : REG_OUTPUT_CE == "CE3" ? 3 : -1;
    localparam integer RST_A = REG_INPUTA_RST == "RST0" ? 0 : REG_INPUTA_RST == "RST1" ? 1 : REG_INPUTA_RST == "RST2" ? 2 : REG_INPUTA_RST == "RST3" ? 3 : -1;
    localparam integer RST_B = REG_INPUTB_RST == "RST0" ? 0 : REG_INPUTB_RST == "RST1" ? 1 : REG_INPUTB_RST == "RST2" ? 2 : REG_INPUTB_RST == "RST3" ? 3 : -1;
    localparam integer RST_P = REG_PIPELINE_RST == "RST0" ? 0 : REG_PIPELINE_RST == "RST1" ? 1 : REG_PIPELINE_RST == "RST2" ? 2 : REG_PIPELINE_RST == "RST3" ? 3 : -1;
    localparam integer RST_O = REG_OUTPUT_RST == "RST0" ? 0 : REG_OUTPUT_RST == "RST1" ? 1 : REG_OUTPUT_RST == "RST2" ? 2 : REG_OUTPUT_RST == "RST3" ? 3 : -1;
    localparam REGA = REG_INPUTA_CLK == "CLK0", REGB = REG_INPUTB_CLK == "CLK0";
    localparam REGP = REG_PIPELINE_CLK == "CLK0", REGO = REG_OUTPUT_CLK == "CLK0";

    initial begin
        if (!(REGA || REG_INPUTA_CLK == "NONE") || !(REGB || REG_INPUTB_CLK == "NONE")
                || !(REGP || REG_PIPELINE_CLK == "NONE") || !(REGO || REG_OUTPUT_CLK == "NONE")
                || REG_INPUTC_CLK != "NONE" || RESETMODE != "SYNC" || MULT_BYPASS != "DISABLED"
                || CE_A < 0 || CE_B < 0 || CE_P < 0 || CE_O < 0 || RST_A < 0 || RST_B < 0 || RST_P < 0 || RST_O < 0) begin
            $display("MULT18X18D model: a mode outside the modelled subset (see hdl/sim/mult18x18d.v)");
            $finish;
        end
    end

    always @(posedge CLK0) begin
        if (rst[RST_A]) a_reg <= 18'd0;
        else if (ce[CE_A]) a_reg <= a;
        if (rst[RST_B]) b_reg <= 18'd0;
        else if (ce[CE_B]) b_reg <= b;
    end

    wire [17:0] a_in = REGA ? a_reg : a;
    wire [17:0] b_in = REGB ? b_reg : b;
    wire signed [36:0] a_ext = {{19{SIGNEDA & a_in[17]}}, a_in};
    wire signed [36:0] b_ext = {{19{SIGNEDB & b_in[17]}}, b_in};
    wire signed [36:0] full = a_ext * b_ext;
    wire [35:0] product = full[35:0];

    always @(posedge CLK0) begin
        if (rst[RST_P]) pipe_reg <= 36'd0;
        else if (ce[CE_P]) pipe_reg <= product;
        if (rst[RST_O]) out_reg <= 36'd0;
        else if (ce[CE_O]) out_reg <= REGP ? pipe_reg : product;
    end

    wire [35:0] p = REGO ? out_reg : REGP ? pipe_reg : product;
    assign {P35, P34, P33, P32, P31, P30, P29, P28, P27, P26, P25, P24, P23, P22, P21, P20, P19, P18, P17, P16, P15, P14, P13, P12, P11, P10, P9, P8, P7, P6, P5, P4, P3, P2, P1, P0} = p;
endmodule
/* verilator lint_on PROCASSINIT */
/* verilator lint_on DECLFILENAME */
/* verilator lint_on UNUSEDPARAM */
/* verilator lint_on UNUSEDSIGNAL */
