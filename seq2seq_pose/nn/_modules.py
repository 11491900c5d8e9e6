"""The torch networks of the thesis, as plain ``nn.Module`` classes.

They know nothing of scikit-learn or skorch: the estimators
:class:`~seq2seq_pose.LSTMOrientationRegressor` and
:class:`~seq2seq_pose.Seq2SeqPositionTranslator` build them through skorch, and
any torch loop can train them.

- :class:`StackedLSTM` -- the orientation network of thesis Fig. 3.4: stacked
  LSTM layers, each with its own width, then a linear ``Dense`` on the last step.
- :class:`Seq2SeqNet` -- the encoder-decoder of thesis Fig. 3.5 (§3.3.2):
  embedded input tokens, an LSTM encoder whose final ``(h, c)`` initialize an
  LSTM decoder, and a dense layer over the target vocabulary; optionally GRU
  cells, a bidirectional encoder and attention (§5.2).
- :class:`SequenceCrossEntropy` -- cross-entropy over every decoder step.
"""

from __future__ import annotations

import torch
from torch import nn
from torch.nn import functional as F

# Gradients below this are flushed to zero in the unrolled encoder (see
# ``unrolled_rnn``): far below anything an optimizer step can resolve, and well
# above float32's subnormal range, whose arithmetic is ~100x slower on x86 CPUs.
GRAD_FLOOR = 1e-30
# ``unroll="auto"`` runs the encoder step by step on CPU beyond this many
# steps: the thesis sentence (~196 tokens) needs it, a front end's ~25 do not.
AUTO_UNROLL_STEPS = 64
# Greedy decoding runs the thesis encoder through ``Seq2SeqNet._encode_final_state``
# from this many rows on: below it, the Python loop's per-step overhead costs
# more than the fused kernel's extra products (one row online).
FAST_ENCODE_ROWS = 16


class StackedLSTM(nn.Module):
    """Stacked LSTM layers, then a linear layer on the last time step.

    Thesis Fig. 3.4 with ``hidden_sizes=(11, 5, 1)``: LSTM(11) -> LSTM(5) ->
    LSTM(1) -> Dense(1, linear). Each layer is its own ``nn.LSTM`` because the
    widths differ (``nn.LSTM(num_layers=k)`` needs one width).

    Parameters
    ----------
    n_features : int
        Width of each input time step.
    hidden_sizes : sequence of int, default=(11, 5, 1)
        Hidden size of each LSTM layer, input side first.
    n_outputs : int, default=1
        Width of the final linear layer.
    dropout : float, default=0.0
        Dropout between LSTM layers (the thesis uses none).

    Examples
    --------
    >>> import torch
    >>> net = StackedLSTM(n_features=4, hidden_sizes=(3, 2))
    >>> net(torch.zeros(8, 7, 4)).shape
    torch.Size([8, 1])
    """

    def __init__(self, n_features, hidden_sizes=(11, 5, 1), n_outputs=1, dropout=0.0):
        super().__init__()
        sizes = [int(n_features), *map(int, hidden_sizes)]
        self.layers = nn.ModuleList(
            nn.LSTM(n_in, n_out, batch_first=True)
            for n_in, n_out in zip(sizes[:-1], sizes[1:])
        )
        self.dropout = nn.Dropout(dropout)
        self.head = nn.Linear(sizes[-1], int(n_outputs))

    def forward(self, X):
        """``X`` of shape ``(batch, steps, n_features)`` -> ``(batch, n_outputs)``."""
        out = X
        for i, layer in enumerate(self.layers):
            if i:
                out = self.dropout(out)
            out, _ = layer(out)
        return self.head(out[:, -1])


class _FlushTinyGrad(torch.autograd.Function):
    """Identity whose backward sets gradients below ``GRAD_FLOOR`` to zero."""

    @staticmethod
    def forward(ctx, x):
        return x.view_as(x)

    @staticmethod
    def backward(ctx, grad):
        return grad.masked_fill(grad.abs() < GRAD_FLOOR, 0.0)


CELLS = {"lstm": nn.LSTM, "gru": nn.GRU}
ATTENTIONS = ("luong", "bahdanau")


def _input_bias(rnn: nn.RNNBase, suffix: str = "") -> torch.Tensor | None:
    """The bias that can be folded into the input side of every step.

    LSTM: ``b_ih + b_hh``. GRU: ``b_ih`` only, since ``b_hh`` of the new gate
    is multiplied by the reset gate (it stays in :func:`unrolled_rnn`).
    """
    if not rnn.bias:
        return None
    bias = getattr(rnn, f"bias_ih_l0{suffix}")
    if rnn.mode == "LSTM":
        bias = bias + getattr(rnn, f"bias_hh_l0{suffix}")
    return bias


def input_gates(rnn: nn.RNNBase, x: torch.Tensor, suffix: str = "") -> torch.Tensor:
    """The input side ``x @ W_ih.T + b`` of every step, time-major.

    ``x`` is batch-first ``(batch, steps, features)``; the result is
    ``(steps, batch, n_gates * hidden_size)``. ``suffix="_reverse"``: the
    backward direction of a bidirectional ``rnn``.
    """
    weight = getattr(rnn, f"weight_ih_l0{suffix}")
    return F.linear(x.transpose(0, 1), weight, _input_bias(rnn, suffix))


def embedded_input_gates(
    rnn: nn.RNNBase, embedding: nn.Embedding, tokens: torch.Tensor, suffix: str = ""
) -> torch.Tensor:
    """:func:`input_gates` of ``embedding(tokens)``, as a lookup in a table.

    ``embedding`` then a linear map is a linear map of the one-hot tokens:
    the table ``E @ W_ih.T + b`` (one row per word) replaces the
    ``(batch * steps, embedding_dim) @ (embedding_dim, 4H)`` product and its
    two backward products by a gather (~30% of an encoder training step).
    """
    weight = getattr(rnn, f"weight_ih_l0{suffix}")
    table = F.linear(embedding.weight, weight, _input_bias(rnn, suffix))
    return F.embedding(tokens.t(), table)


class _LSTMSequence(torch.autograd.Function):
    """A one-layer LSTM over all steps, with a hand-written backward.

    ``forward(gates_x, w_hh)`` takes the input side of every step,
    time-major ``(steps, batch, 4 * hidden)`` (biases folded in, see
    :func:`input_gates`), and returns all hidden states ``(steps, batch,
    hidden)`` and the final cell state ``(batch, hidden)``, from zero
    initial states. The maths are ``nn.LSTM``'s. Why not autograd over a
    Python loop: each step then records ~15 nodes whose bookkeeping cost
    more than the step's arithmetic; here the forward runs without a graph
    into preallocated buffers, and the backward is one loop of ~8 tensor
    operations per step plus one matrix product for ``w_hh``'s gradient
    over all steps at once.

    The gradient flowing back through time into each ``h`` and ``c`` is
    flushed to zero below ``GRAD_FLOOR`` (see :func:`unrolled_rnn`).
    """

    @staticmethod
    def forward(ctx, gates_x, w_hh):
        steps, batch, n_gates = gates_x.shape
        H = n_gates // 4
        acts = torch.empty_like(gates_x)  # i, f, g, o after their activations
        cs = gates_x.new_zeros(steps + 1, batch, H)  # cs[0]: the zero start
        tanh_cs = gates_x.new_empty(steps, batch, H)
        hs = torch.empty_like(tanh_cs)
        pre = gates_x.new_empty(batch, n_gates)
        w_hh_t = w_hh.t()
        h = gates_x.new_zeros(batch, H)
        for t in range(steps):
            a = acts[t]
            torch.addmm(gates_x[t], h, w_hh_t, out=pre)
            torch.sigmoid(pre, out=a)
            torch.tanh(pre[:, 2 * H : 3 * H], out=a[:, 2 * H : 3 * H])
            c = torch.mul(a[:, H : 2 * H], cs[t], out=cs[t + 1])
            c.addcmul_(a[:, :H], a[:, 2 * H : 3 * H])
            torch.tanh(c, out=tanh_cs[t])
            h = torch.mul(a[:, 3 * H :], tanh_cs[t], out=hs[t])
        ctx.save_for_backward(acts, cs, tanh_cs, hs, w_hh)
        return hs, cs[-1]

    @staticmethod
    def backward(ctx, grad_hs, grad_c):
        acts, cs, tanh_cs, hs, w_hh = ctx.saved_tensors
        steps, batch, n_gates = acts.shape
        H = n_gates // 4
        grad_pre = torch.empty_like(acts)
        # Per step, on small tensors that stay in cache: what multiplies each
        # gate's output (c's gradient for i, f, g; h's for o), times the
        # derivative of its activation.
        partners = acts.new_empty(batch, n_gates)
        slope = torch.empty_like(partners)
        one = acts.new_ones(())
        grad_h_next = None
        grad_c = acts.new_zeros(batch, H) if grad_c is None else grad_c
        for t in range(steps - 1, -1, -1):
            a = acts[t]
            i, f, g, o = a[:, :H], a[:, H : 2 * H], a[:, 2 * H : 3 * H], a[:, 3 * H :]
            gh = grad_hs[t] if grad_h_next is None else grad_hs[t] + grad_h_next
            # hardshrink: zero where |x| <= GRAD_FLOOR, in one kernel.
            gh = F.hardshrink(gh, GRAD_FLOOR)
            # d h / d c = o (1 - tanh(c)^2) = o - h tanh(c)
            h_to_c = torch.addcmul(o, hs[t], tanh_cs[t], value=-1)
            gc = F.hardshrink(grad_c, GRAD_FLOOR).addcmul_(gh, h_to_c)
            torch.cat([g, cs[t], i, tanh_cs[t]], dim=1, out=partners)
            torch.addcmul(a, a, a, value=-1, out=slope)  # sigmoid' = a - a^2
            torch.addcmul(one, g, g, value=-1, out=slope[:, 2 * H : 3 * H])  # tanh'
            out = torch.mul(
                torch.cat([gc, gc, gc, gh], dim=1), partners, out=grad_pre[t]
            )
            out.mul_(slope)
            grad_h_next = out @ w_hh
            grad_c = gc * f
        # h before the first step is zero: it adds nothing to w_hh's gradient.
        grad_w = grad_pre[1:].reshape(-1, n_gates).t() @ hs[:-1].reshape(-1, H)
        return grad_pre, grad_w


def unrolled_rnn(
    rnn: nn.RNNBase, gates_x: torch.Tensor, suffix: str = "", outputs: bool = False
):
    """Outputs and final state of one direction of a one-layer LSTM or GRU.

    ``gates_x`` is the input side of every step, time-major (see
    :func:`input_gates`); pass it flipped in time with ``suffix="_reverse"``
    for the backward direction. Same maths and weights as ``rnn(x)``, written
    out so that the gradient flowing back through time is flushed to zero
    once negligible. Over ~200 steps it decays into float32 subnormals
    (at least while the weights are near their initialization), on which the
    fused CPU backward of ``nn.LSTM`` runs ~10x slower; the fused kernel
    cannot be helped from outside (``torch.set_flush_denormal`` is global
    and reaches only the calling thread). An LSTM runs through
    :class:`_LSTMSequence` (a hand-written backward), a GRU step by step
    under autograd.

    Returns ``(out, state)``: ``out`` the ``(steps, batch, hidden_size)``
    hidden states if ``outputs`` (for attention) else None; ``state`` the
    final ``(h, c)`` (LSTM) or ``h`` (GRU), each ``(1, batch, hidden_size)``.
    """
    w_hh = getattr(rnn, f"weight_hh_l0{suffix}")
    if rnn.mode == "LSTM":
        hs, c = _LSTMSequence.apply(gates_x, w_hh)
        state = (hs[-1].unsqueeze(0), c.unsqueeze(0))
        return (hs if outputs else None), state
    h = gates_x.new_zeros(gates_x.shape[1], rnn.hidden_size)
    w_hh_t = w_hh.t()
    hs = []
    b_hh = getattr(rnn, f"bias_hh_l0{suffix}") if rnn.bias else None
    for gx in gates_x.unbind(0):
        gh = h @ w_hh_t if b_hh is None else torch.addmm(b_hh, h, w_hh_t)
        xr, xz, xn = gx.chunk(3, dim=1)
        hr, hz, hn = gh.chunk(3, dim=1)
        r, z = torch.sigmoid(xr + hr), torch.sigmoid(xz + hz)
        n = torch.tanh(xn + r * hn)
        h = _FlushTinyGrad.apply(n + z * (h - n))
        if outputs:
            hs.append(h)
    state = h.unsqueeze(0)
    return (torch.stack(hs) if outputs else None), state


class Seq2SeqNet(nn.Module):
    """LSTM encoder-decoder over token ids (thesis Fig. 3.5).

    The encoder reads the embedded input sentence; its final ``(h, c)``
    initialize the decoder, which reads the embedded target sequence
    shifted right (``[START_, x, y]``, teacher forcing) and predicts the next
    token at each step (``[x, y, _END]``) through a dense layer over the
    target vocabulary. :meth:`greedy_decode` is the inference decoder of
    §3.3.2.B: it feeds back its own previous prediction.

    ``cell``, ``bidirectional`` and ``attention`` are the architecture
    variants the thesis names as future work (§5.2); the defaults are the
    thesis network, with the same weights for the same seed.

    Parameters
    ----------
    n_input_words : int
        Size of the input vocabulary (embedding rows).
    n_target_words : int
        Size of the target vocabulary (decoder embedding rows and outputs).
    embedding_dim : int, default=64
        Width of both embeddings.
    hidden_size : int, default=100
        Width of the encoder and decoder LSTMs (the thesis uses 100).
    dropout : float, default=0.0
        Dropout on the embeddings and on the decoder output.
    unroll : bool or "auto", default="auto"
        Run the encoder step by step with gradient flushing (see
        :func:`unrolled_rnn`) while training. ``"auto"``: only on CPU, where
        it is several times faster than the fused kernel; the fused
        ``nn.LSTM`` / ``nn.GRU`` is always used without gradients (prediction).
    cell : {"lstm", "gru"}, default="lstm"
        Recurrent cell of the encoder and decoder (a GRU carries one state).
    bidirectional : bool, default=False
        Bidirectional encoder. Its final forward and backward states are
        concatenated and mapped to ``hidden_size`` by a linear ``bridge`` (one
        per state: ``h``, and ``c`` for an LSTM) to initialize the decoder.
    attention : {"luong", "bahdanau"} or None, default=None
        The decoder attends over all encoder outputs. ``"luong"``: a
        "general" score ``dec_out . W enc_out`` after each decoder step, then
        ``tanh(W_c [context, dec_out])`` feeds the dense layer. ``"bahdanau"``:
        an additive score ``v . tanh(W_q h_prev + W_k enc_out)`` from the
        previous decoder state before each step; the context is concatenated
        to the decoder input.
    front_end_stride : int or None, default=None
        A learned front end over the embedded sentence: a ``Conv1d`` with
        kernel and stride ``front_end_stride`` turns every block of that many
        neighbouring tokens (beams) into one encoder step, so the encoder
        reads ``ceil(n_tokens / stride)`` steps instead of ``n_tokens`` (the
        last block is padded with zeros).
        None: the thesis encoder, one step per token.

    Examples
    --------
    >>> import torch
    >>> net = Seq2SeqNet(n_input_words=10, n_target_words=6, embedding_dim=4,
    ...                  hidden_size=5)
    >>> tokens = torch.randint(0, 10, (3, 12))
    >>> net(tokens, torch.tensor([[2, 4, 5]] * 3)).shape
    torch.Size([3, 3, 6])
    >>> net.greedy_decode(tokens, n_steps=2, start_id=2).shape
    torch.Size([3, 2])
    >>> net = Seq2SeqNet(10, 6, embedding_dim=4, hidden_size=5, cell="gru",
    ...                  bidirectional=True, attention="bahdanau")
    >>> net.greedy_decode(tokens, n_steps=2, start_id=2).shape
    torch.Size([3, 2])
    >>> net = Seq2SeqNet(10, 6, embedding_dim=4, hidden_size=5, front_end_stride=4)
    >>> net.encoder_steps(12)
    3
    """

    def __init__(
        self,
        n_input_words,
        n_target_words,
        embedding_dim=64,
        hidden_size=100,
        dropout=0.0,
        unroll="auto",
        cell="lstm",
        bidirectional=False,
        attention=None,
        front_end_stride=None,
    ):
        super().__init__()
        if cell not in CELLS:
            raise ValueError(f"cell must be one of {sorted(CELLS)}, got {cell!r}")
        if attention is not None and attention not in ATTENTIONS:
            raise ValueError(
                f"attention must be one of {ATTENTIONS} or None, got {attention!r}"
            )
        if front_end_stride is not None and int(front_end_stride) < 1:
            raise ValueError(
                f"front_end_stride must be a positive int or None, got "
                f"{front_end_stride!r}"
            )
        self.stride = None if front_end_stride is None else int(front_end_stride)
        self.unroll = unroll
        self.attention = attention
        rnn = CELLS[cell]
        emb, hid = int(embedding_dim), int(hidden_size)
        enc_width = hid * (2 if bidirectional else 1)
        dec_in = emb + (enc_width if attention == "bahdanau" else 0)
        # Created in the thesis network's order: the defaults draw the same
        # initial weights from the same seed; the variants' layers come after.
        self.source_embedding = nn.Embedding(int(n_input_words), emb)
        self.target_embedding = nn.Embedding(int(n_target_words), emb)
        self.encoder = rnn(emb, hid, batch_first=True, bidirectional=bidirectional)
        self.decoder = rnn(dec_in, hid, batch_first=True)
        self.dropout = nn.Dropout(dropout)
        self.head = nn.Linear(hid, int(n_target_words))
        if bidirectional:
            n_states = 2 if cell == "lstm" else 1
            self.bridge = nn.ModuleList(
                nn.Linear(enc_width, hid) for _ in range(n_states)
            )
        if attention == "luong":
            self.attn_key = nn.Linear(enc_width, hid, bias=False)
            self.attn_combine = nn.Linear(enc_width + hid, hid)
        elif attention == "bahdanau":
            self.attn_key = nn.Linear(enc_width, hid, bias=False)
            self.attn_query = nn.Linear(hid, hid)
            self.attn_score = nn.Linear(hid, 1, bias=False)
        if self.stride is not None:
            self.front_end = nn.Conv1d(emb, emb, self.stride, stride=self.stride)

    def encoder_steps(self, n_tokens: int) -> int:
        """Encoder steps for a sentence of ``n_tokens`` tokens."""
        return n_tokens if self.stride is None else -(-n_tokens // self.stride)

    def _unrolled(self, tokens):
        if not (self.training and torch.is_grad_enabled()):
            return False
        if self.unroll == "auto":
            # Subnormal gradients need long sentences: a front end's few
            # steps run faster through the fused kernel.
            long = self.encoder_steps(tokens.shape[1]) > AUTO_UNROLL_STEPS
            return tokens.device.type == "cpu" and long
        return bool(self.unroll)

    def encoder_input(self, tokens):
        """The encoder input ``(batch, steps, embedding_dim)`` of ``tokens``: the
        embedded tokens, or the front end's blocks of them."""
        embedded = self.dropout(self.source_embedding(tokens))
        if self.stride is None:
            return embedded
        pad = self.encoder_steps(tokens.shape[1]) * self.stride - tokens.shape[1]
        blocks = F.pad(embedded.transpose(1, 2), (0, pad))  # zeros: a whole block
        return self.front_end(blocks).transpose(1, 2)

    def _run_encoder(self, tokens, outputs):
        """``nn.LSTM``/``nn.GRU`` convention: batch-first outputs (or None), state."""
        if not self._unrolled(tokens):
            out, state = self.encoder(self.encoder_input(tokens))
            return (out if outputs else None), state
        if self.stride is not None or (self.training and self.dropout.p > 0):
            embedded = self.encoder_input(tokens)

            def gates(suffix):
                return input_gates(self.encoder, embedded, suffix)
        else:

            def gates(suffix):
                return embedded_input_gates(
                    self.encoder, self.source_embedding, tokens, suffix
                )

        out, state = unrolled_rnn(self.encoder, gates(""), outputs=outputs)
        if not self.encoder.bidirectional:
            return (None if out is None else out.transpose(0, 1)), state
        out_b, state_b = unrolled_rnn(
            self.encoder, gates("_reverse").flip(0), "_reverse", outputs=outputs
        )
        if outputs:
            out = torch.cat([out, out_b.flip(0)], dim=2).transpose(0, 1)
        if isinstance(state, tuple):
            state = tuple(torch.cat(pair) for pair in zip(state, state_b))
        else:
            state = torch.cat([state, state_b])
        return out, state

    def _bridge(self, state):
        """Forward and backward final states, concatenated, to ``hidden_size``."""
        states = state if isinstance(state, tuple) else (state,)
        # (2, batch, H) -> (1, batch, 2H): [forward, backward] per row.
        merged = tuple(
            linear(torch.cat([s[0], s[1]], dim=1)).unsqueeze(0)
            for linear, s in zip(self.bridge, states)
        )
        return merged if isinstance(state, tuple) else merged[0]

    def encode(self, tokens):
        """Initial decoder state and the attention memory (or None).

        The state is ``(h, c)`` (LSTM) or ``h`` (GRU), each
        ``(1, batch, hidden_size)``; the memory is ``(outputs, keys)``, the
        batch-first encoder outputs and their projections.
        """
        out, state = self._run_encoder(tokens, outputs=self.attention is not None)
        if self.encoder.bidirectional:
            state = self._bridge(state)
        if self.attention is None:
            return state
        return state, (out, self.attn_key(out))

    def _split(self, encoded):
        return encoded if self.attention is not None else (encoded, None)

    def decode(self, decoder_input, state, memory=None):
        """Logits ``(batch, steps, n_target_words)`` and the decoder state."""
        embedded = self.dropout(self.target_embedding(decoder_input))
        if self.attention == "bahdanau":
            out, state = self._bahdanau_steps(embedded, state, memory)
        else:
            out, state = self.decoder(embedded, state)
        if self.attention == "luong":
            values, keys = memory
            weights = torch.softmax(out @ keys.transpose(1, 2), dim=2)
            context = weights @ values
            out = torch.tanh(self.attn_combine(torch.cat([context, out], dim=2)))
        return self.head(self.dropout(out)), state

    def _bahdanau_steps(self, embedded, state, memory):
        """Decoder steps, each fed ``[input, context]`` scored from the last state."""
        values, keys = memory
        outs = []
        for x in embedded.unbind(1):
            h_prev = (state[0] if isinstance(state, tuple) else state)[-1]
            scores = self.attn_score(
                torch.tanh(keys + self.attn_query(h_prev).unsqueeze(1))
            )
            context = (torch.softmax(scores, dim=1) * values).sum(dim=1)
            out, state = self.decoder(
                torch.cat([x, context], dim=1).unsqueeze(1), state
            )
            outs.append(out)
        return torch.cat(outs, dim=1), state

    def forward(self, tokens, decoder_input):
        """Teacher-forced logits of shape ``(batch, steps, n_target_words)``."""
        state, memory = self._split(self.encode(tokens))
        return self.decode(decoder_input, state, memory)[0]

    def _plain_lstm(self) -> bool:
        """Whether this is the thesis encoder: one LSTM direction, one step
        per token, no attention."""
        return (
            self.encoder.mode == "LSTM"
            and not self.encoder.bidirectional
            and self.stride is None
            and self.attention is None
        )

    @torch.no_grad()
    def _encode_final_state(self, tokens):
        """The final ``(h, c)`` of the thesis encoder, for inference.

        What ``self.encoder(self.encoder_input(tokens))`` returns (in eval
        mode, equal within float32 rounding), for less work:

        - the input side of every step is looked up in a table of
          ``embedding @ W_ih.T + b`` per word (see
          :func:`embedded_input_gates`), which drops the product of every
          embedded token with ``W_ih`` (two fifths of the fused kernel's
          arithmetic with the thesis sizes);
        - both tanh are sigmoids, ``tanh(x) = 2 sigmoid(2x) - 1``: torch's
          CPU sigmoid is several times faster than its tanh, and with the gates
          reordered ``i, f, o, g`` and the ``g`` columns of the table and of
          ``W_hh`` doubled (exact in floating point), one sigmoid call covers
          all four gates. The cell is kept as ``2c`` (exact too), so
          ``tanh(c)`` is one sigmoid of it;
        - each step writes into preallocated buffers.
        """
        lstm = self.encoder
        H = lstm.hidden_size
        # PyTorch's gate order is i, f, g, o: move g last and double it.
        order = torch.arange(4 * H, device=tokens.device).view(4, H)
        order = order[[0, 1, 3, 2]].flatten()
        scale = torch.ones(4 * H, device=tokens.device)
        scale[3 * H :] = 2.0
        table = F.linear(
            self.source_embedding.weight, lstm.weight_ih_l0, _input_bias(lstm)
        )
        table = (table[:, order] * scale).contiguous()
        w_hh_t = (lstm.weight_hh_l0.t()[:, order] * scale).contiguous()
        h = table.new_zeros(tokens.shape[0], H)
        c2 = torch.zeros_like(h)  # 2c
        half_tanh = torch.empty_like(h)  # (tanh(c) + 1) / 2
        gates = table.new_empty(tokens.shape[0], 4 * H)
        acts = torch.empty_like(gates)
        i, f, o, g = acts.split(H, dim=1)
        for step in tokens.t().contiguous():
            torch.index_select(table, 0, step, out=gates)
            gates.addmm_(h, w_hh_t)
            torch.sigmoid(gates, out=acts)
            g.mul_(4.0).sub_(2.0)  # 2 tanh(g)
            c2.mul_(f).addcmul_(i, g)
            torch.sigmoid(c2, out=half_tanh)
            torch.mul(o, half_tanh, out=h)
            h.mul_(2.0).sub_(o)  # o tanh(c)
        return h.unsqueeze(0), c2.mul_(0.5).unsqueeze(0)

    @torch.no_grad()
    def greedy_decode(self, tokens, n_steps, start_id, banned=None):
        """Token ids ``(batch, n_steps)``, each the argmax given the previous one.

        Batched over rows: the loop runs over the ``n_steps`` decoder steps
        only. ``banned`` lists target ids never to predict (the special
        tokens), whose logits are set to ``-inf`` before the argmax.
        """
        if self._plain_lstm() and tokens.shape[0] >= FAST_ENCODE_ROWS:
            state, memory = self._encode_final_state(tokens), None
        else:
            state, memory = self._split(self.encode(tokens))
        step = torch.full((tokens.shape[0], 1), start_id, device=tokens.device)
        banned = (
            None if banned is None else torch.as_tensor(banned, device=tokens.device)
        )
        ids = []
        for _ in range(n_steps):
            logits, state = self.decode(step, state, memory)
            logits = logits[:, -1]
            if banned is not None and banned.numel():
                logits = logits.index_fill(1, banned, float("-inf"))
            step = logits.argmax(dim=1, keepdim=True)
            ids.append(step)
        return torch.cat(ids, dim=1)


class SequenceCrossEntropy(nn.CrossEntropyLoss):
    """Cross-entropy of ``(batch, steps, classes)`` logits against ``(batch, steps)``.

    ``nn.CrossEntropyLoss`` wants the classes on axis 1; this moves them
    there, so every ``nn.CrossEntropyLoss`` argument (``label_smoothing``,
    ``ignore_index`` ...) applies per decoder step.

    Examples
    --------
    >>> import torch
    >>> loss = SequenceCrossEntropy()
    >>> float(loss(torch.zeros(2, 3, 4), torch.zeros(2, 3, dtype=torch.long)))
    1.386...
    """

    def forward(self, input, target):
        return super().forward(input.transpose(1, 2), target)
