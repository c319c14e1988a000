"""A deep first-in first-out buffer whose block RAMs never share a cycle with a multiplexer.

Spec: ``docs/matcher.md`` (the dispatcher's feature buffer). A FIFO of thousands of entries in one
memory is built from several block RAMs stacked in depth, and their outputs are multiplexed: the
RAM's slow clock-to-output (5.8 ns on an ECP5 without its output register, which Yosys does not
infer) and that multiplexer then share one cycle. Here the entries go round robin into banks that are
each one block RAM deep, every bank's output is copied into its own register, and the multiplexer
follows those registers.
"""

from amaranth import Cat, Module, Mux, Signal
from amaranth.lib import wiring
from amaranth.lib.fifo import SyncFIFOBuffered
from amaranth.lib.wiring import In, Out

#: Entries of one bank: one row of 18-kbit block RAMs (2K × 9 on the ECP5 and the Virtex-4).
BANK_ENTRIES = 2048


class BankedFIFO(wiring.Component):
    """FIFO of ``depth`` entries of ``width`` bits, read with one cycle of latency.

    Entry n is kept in bank n mod ``banks``; writes and reads both go round robin, so the banks'
    levels differ by one at most and each bank needs ``ceil((depth − 1) / banks) + 1`` entries.

    Parameters
    ----------
    width : int
        Bits per entry.
    depth : int
        Entries held (``w_rdy`` is low while ``depth`` are held).
    bank_entries : int
        The most entries of one bank (:data:`BANK_ENTRIES`; smaller in tests).

    Attributes
    ----------
    w_data, w_en, w_rdy :
        Write: ``w_data`` is taken in a cycle with ``w_en & w_rdy``.
    r_en, r_rdy :
        Read: an entry is taken in a cycle with ``r_en & r_rdy``.
    r_data : Out(width)
        From the cycle after a take, the entry taken; it holds until the next take.
    level : Out(range(depth + 1))
        Entries held.
    """

    def __init__(self, width, depth, bank_entries=BANK_ENTRIES):
        if depth < 1 or bank_entries < 2:
            raise ValueError(f"a FIFO holds at least 1 entry in banks of 2 at least, not {depth} in {bank_entries}")
        self.width, self.depth = width, depth
        self.banks = -(-depth // bank_entries)
        self.bank_depth = -(-(depth - 1) // self.banks) + 1
        super().__init__({
            "w_data": In(width), "w_en": In(1), "w_rdy": Out(1),
            "r_en": In(1), "r_rdy": Out(1), "r_data": Out(width),
            "level": Out(range(depth + 1)),
        })

    def elaborate(self, platform):
        m = Module()
        B = self.banks
        banks = [SyncFIFOBuffered(width=self.width, depth=self.bank_depth) for _ in range(B)]
        for j, bank in enumerate(banks):
            m.submodules[f"bank{j}"] = bank
        w_sel, r_sel, taken = Signal(range(B)), Signal(range(B)), Signal(range(B))
        copies = [Signal(self.width, name=f"copy{j}") for j in range(B)]

        write = self.w_en & self.w_rdy
        read = self.r_en & self.r_rdy
        # `level < depth` of the next level, in a register (timing: in the whole ECP5 sensor the
        # compare, the writer's enable beside the writer and the banks' levels lay on one path across
        # the chip and back, 86.6 MHz).
        room = Signal(init=1)
        nxt = self.level + write - read
        m.d.sync += [self.level.eq(nxt), room.eq(nxt < self.depth)]
        m.d.comb += [
            self.w_rdy.eq(room),
            self.r_rdy.eq(Cat(*(bank.r_rdy for bank in banks)).bit_select(r_sel, 1)),
            self.r_data.eq(Cat(*copies).word_select(taken, self.width)),
        ]
        for j, bank in enumerate(banks):
            take = read & (r_sel == j)
            m.d.comb += [bank.w_data.eq(self.w_data), bank.w_en.eq(write & (w_sel == j)), bank.r_en.eq(take)]
            with m.If(take):                             # nothing between the block RAM and this but its enable
                m.d.sync += copies[j].eq(bank.r_data)
        with m.If(write):
            m.d.sync += w_sel.eq(Mux(w_sel == B - 1, 0, w_sel + 1))
        with m.If(read):
            m.d.sync += [r_sel.eq(Mux(r_sel == B - 1, 0, r_sel + 1)), taken.eq(r_sel)]
        return m

