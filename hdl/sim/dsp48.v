// Behavioural model of the Xilinx Virtex-4 DSP48 slice, for simulation only: the mode
// heliovision.hdl.dsp48 uses (docs/implementation.md). The adder alone, P = Z - (X + Y + CARRYIN) with
// SUBTRACT = 1 or Z + (X + Y + CARRYIN) with 0, for X = A:B (the two 18-bit inputs concatenated, A high,
// sign-extended to 48 bits) or 0, Y = 0, Z = C or 0; no input, multiplier or control registers, and the
// output register on (PREG = 1) with its clock enable CEP and synchronous reset RSTP. Other modes (the
// multiplier, cascades, PCIN, P feedback, other registers) stop the simulation with a message instead of
// being simulated wrongly: the parameters at time 0, OPMODE and the carry input at each clock edge.
// Written from Xilinx's XtremeDSP for Virtex-4 FPGAs user guide (UG073), its OPMODE table.
// Lint (docs/lint.md): waived here are the declared ports and parameters outside the modelled subset
// (their values are checked, not used), the file's name (that of the model, not the module's) and the
// register's initial 0 beside its reset. The cascade outputs BCOUT and PCOUT are not declared: a design
// that connects them fails to build.
/* verilator lint_off UNUSEDSIGNAL */
/* verilator lint_off UNUSEDPARAM */
/* verilator lint_off DECLFILENAME */
/* verilator lint_off PROCASSINIT */
module DSP48 #(
    parameter integer AREG = 1, parameter integer BREG = 1, parameter integer CREG = 1,
    parameter integer MREG = 1, parameter integer PREG = 1, parameter integer CARRYINREG = 1,
    parameter integer CARRYINSELREG = 1, parameter integer OPMODEREG = 1, parameter integer SUBTRACTREG = 1,
    parameter B_INPUT = "DIRECT", parameter LEGACY_MODE = "MULT18X18S"
) (
    input  wire [17:0] A, B, BCIN,
    input  wire [47:0] C, PCIN,
    input  wire CARRYIN, SUBTRACT,
    input  wire [6:0] OPMODE,
    input  wire [1:0] CARRYINSEL,
    input  wire CLK, CEA, CEB, CEC, CEM, CECARRYIN, CECINSUB, CECTRL, CEP,
    input  wire RSTA, RSTB, RSTC, RSTM, RSTCARRYIN, RSTCTRL, RSTP,
    output wire [47:0] P
);
    reg [47:0] p_reg = 48'd0;

    initial begin
        if (AREG != 0 || BREG != 0 || CREG != 0 || MREG != 0 || PREG != 1 || CARRYINREG != 0
                || CARRYINSELREG != 0 || OPMODEREG != 0 || SUBTRACTREG != 0 || B_INPUT != "DIRECT") begin
            $display("DSP48 model: registers or inputs outside the modelled subset (see hdl/sim/dsp48.v)");
            $finish;
        end
    end

    // X: 00 zero, 11 A:B; Y: 00 zero; Z: 000 zero, 011 C (UG073, OPMODE).
    wire x_ab = OPMODE[1:0] == 2'b11;
    wire z_c = OPMODE[6:4] == 3'b011;
    wire modelled = (OPMODE[1:0] == 2'b00 || x_ab) && OPMODE[3:2] == 2'b00
                    && (OPMODE[6:4] == 3'b000 || z_c) && CARRYINSEL == 2'b00;
    wire [47:0] x = x_ab ? {{12{A[17]}}, A, B} : 48'd0;
    wire [47:0] z = z_c ? C : 48'd0;
    wire [47:0] xy = x + {47'd0, CARRYIN};
    wire [47:0] sum = SUBTRACT ? z - xy : z + xy;

    always @(posedge CLK) begin
        if (!modelled) begin
            $display("DSP48 model: OPMODE %b or CARRYINSEL %b outside the modelled subset (see hdl/sim/dsp48.v)",
                     OPMODE, CARRYINSEL);
            $finish;
        end
        if (RSTP) p_reg <= 48'd0;
        else if (CEP) p_reg <= sum;
    end
    assign P = p_reg;
endmodule
