"""A convolutional LSTM cell: the recurrent unit of the video predictor."""

from __future__ import annotations

import torch
from torch import Tensor, nn

LSTMState = tuple[Tensor, Tensor]


class ConvLSTMCell(nn.Module):
    """LSTM whose gates are convolutions over the input and hidden feature maps.

    One convolution computes all four gates from ``[input, hidden]``, which is one large
    GEMM rather than eight small ones.
    """

    def __init__(self, in_channels: int, hidden_channels: int, kernel_size: int = 3):
        super().__init__()
        self.hidden_channels = hidden_channels
        self.gates = nn.Conv2d(
            in_channels + hidden_channels, 4 * hidden_channels, kernel_size,
            padding=kernel_size // 2,
        )
        # A forget-gate bias of 1 keeps the cell state alive early in training.
        with torch.no_grad():
            self.gates.bias.zero_()
            self.gates.bias[hidden_channels:2 * hidden_channels].fill_(1.0)

    def initial_state(self, inputs: Tensor) -> LSTMState:
        """Zero hidden and cell maps matching ``inputs`` (B, C, H, W) in batch, size and layout.

        The state is at least float32: under bf16 autocast the gates are bf16, but a bf16
        cell state would lose precision at every step of a long rollout.
        """
        b, _, h, w = inputs.shape
        dtype = torch.promote_types(inputs.dtype, torch.float32)
        zeros = inputs.new_zeros(b, self.hidden_channels, h, w, dtype=dtype)
        if inputs.is_contiguous(memory_format=torch.channels_last):
            zeros = zeros.contiguous(memory_format=torch.channels_last)
        return zeros, zeros

    def forward(self, inputs: Tensor, state: LSTMState | None = None) -> tuple[Tensor, LSTMState]:
        """One step: returns the new hidden map (the output) and the new (hidden, cell) state."""
        hidden, cell = self.initial_state(inputs) if state is None else state
        gates = self.gates(torch.cat([inputs, hidden.to(inputs.dtype)], dim=1))
        i, f, o, g = gates.chunk(4, dim=1)
        cell = torch.sigmoid(f) * cell + torch.sigmoid(i) * torch.tanh(g)
        hidden = torch.sigmoid(o) * torch.tanh(cell)
        return hidden, (hidden, cell)
