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
        """Zero hidden and cell maps matching ``inputs`` (B, C, H, W) in batch, size, dtype and layout.

        Under bf16 autocast the state is bf16 too: a float32 cell state made a bf16 rollout a
        third slower (mixed-dtype elementwise passes) and no more accurate over 15 steps.
        """
        b, _, h, w = inputs.shape
        zeros = inputs.new_zeros(b, self.hidden_channels, h, w)
        if inputs.is_contiguous(memory_format=torch.channels_last):
            zeros = zeros.contiguous(memory_format=torch.channels_last)
        return zeros, zeros

    def forward(self, inputs: Tensor, state: LSTMState | None = None) -> tuple[Tensor, LSTMState]:
        """One step: returns the new hidden map (the output) and the new (hidden, cell) state."""
        hidden, cell = self.initial_state(inputs) if state is None else state
        gates = self.gates(torch.cat([inputs, hidden.to(inputs.dtype)], dim=1))
        # One sigmoid over all gates: on the CPU elementwise passes, not the convolution,
        # dominate a bf16 step, and torch.tanh costs about twice torch.sigmoid. The candidate
        # is therefore tanh(g / 2) = 2 sigmoid(g) - 1, an equivalent parametrisation.
        i, f, o, g = torch.sigmoid(gates).chunk(4, dim=1)
        cell = torch.addcmul(f * cell, i, 2.0 * g - 1.0)
        hidden = o * (2.0 * torch.sigmoid(2.0 * cell) - 1.0)
        return hidden, (hidden, cell)
