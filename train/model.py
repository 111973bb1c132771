"""YOLOv3-tiny as in darknet's yolov3-tiny.cfg, with a width multiplier and
3 (RGB, or RBS: green replaced by S) or 4 (RGB-S) input channels.

Layers (cfg numbering): six 3x3 conv+BN+leaky stages 16..512 channels with
2x2 max-pools (the last pool has stride 1 and pads right/bottom), conv 1024,
conv 256 (1x1) -> head 1 (conv 512, conv 3*(5+C) 1x1, stride 32); route back,
conv 128 (1x1), 2x upsample, concatenated with the stride-16 features (layer
8), conv 256 -> head 2 (3*(5+C), stride 16). Every channel count except the
heads' is scaled by `width`. The heads output raw logits in darknet's layout
[anchor][x, y, w, h, objectness, classes][gy][gx]; decoding (sigmoid + cell
offset, anchor * exp) happens in the Rust detector (host/src/detector/decode.rs)
and in the loss here.

With `late_s`, the input is still RGB-S, but S skips the first three
stages: the RGB planes go through them alone, and S, averaged over each
8x8 cell, joins their stride-8 features as one more channel of the fourth
conv (late fusion, which the paper names as future work).
"""
import torch
from torch import nn
import torch.nn.functional as F


def _conv(cin, cout, k, eps=1e-5):
    return nn.Sequential(
        nn.Conv2d(cin, cout, k, 1, k // 2, bias=False),
        nn.BatchNorm2d(cout, eps=eps),
        nn.LeakyReLU(0.1, inplace=True),
    )


class YoloV3Tiny(nn.Module):
    def __init__(self, in_channels=3, classes=3, width=1.0, late_s=False, darknet=False):
        super().__init__()
        c = lambda n: max(4, int(round(n * width)))
        # Darknet's numerics (train/darknet.py): batch norm's epsilon 1e-6,
        # and the stride-1 pool's right and bottom edge padded by repeating
        # the edge, which for a maximum is darknet's ignoring of the outside.
        # Without it (the render-trained models): epsilon 1e-5, zero padding.
        self.darknet = darknet
        eps = 1e-6 if darknet else 1e-5
        conv = lambda cin, cout, k: _conv(cin, cout, k, eps)
        pad = nn.ReplicationPad2d((0, 1, 0, 1)) if darknet else nn.ZeroPad2d((0, 1, 0, 1))
        self.classes = classes
        self.late_s = late_s
        out = 3 * (5 + classes)
        if late_s:
            if in_channels != 4:
                raise ValueError("late fusion takes RGB-S (4 channels)")
            self.stem = nn.Sequential(
                conv(3, c(16), 3), nn.MaxPool2d(2, 2),
                conv(c(16), c(32), 3), nn.MaxPool2d(2, 2),
                conv(c(32), c(64), 3), nn.MaxPool2d(2, 2),
            )
            self.stage1 = nn.Sequential(
                conv(c(64) + 1, c(128), 3), nn.MaxPool2d(2, 2),
                conv(c(128), c(256), 3),  # layer 8: the stride-16 route
            )
        else:
            self.stage1 = nn.Sequential(
                conv(in_channels, c(16), 3), nn.MaxPool2d(2, 2),
                conv(c(16), c(32), 3), nn.MaxPool2d(2, 2),
                conv(c(32), c(64), 3), nn.MaxPool2d(2, 2),
                conv(c(64), c(128), 3), nn.MaxPool2d(2, 2),
                conv(c(128), c(256), 3),  # layer 8: the stride-16 route
            )
        self.stage2 = nn.Sequential(
            nn.MaxPool2d(2, 2),
            conv(c(256), c(512), 3),
            pad, nn.MaxPool2d(2, 1),
            conv(c(512), c(1024), 3),
            conv(c(1024), c(256), 1),  # layer 13
        )
        self.head32 = nn.Sequential(conv(c(256), c(512), 3), nn.Conv2d(c(512), out, 1))
        self.lateral = conv(c(256), c(128), 1)
        self.head16 = nn.Sequential(conv(c(128) + c(256), c(256), 3), nn.Conv2d(c(256), out, 1))
        # Start with low objectness (prior ~1 %) so early training is stable.
        for head in (self.head32[-1], self.head16[-1]):
            bias = head.bias.detach().view(3, 5 + classes)
            bias[:, 4] = -4.6
            bias[:, 5:] = -2.0
            head.bias = nn.Parameter(bias.view(-1).clone())

    def forward(self, x):
        if self.late_s:
            rgb, s = x[:, :3], x[:, 3:]
            x = torch.cat([self.stem(rgb), F.avg_pool2d(s, 8)], 1)
        route8 = self.stage1(x)
        route13 = self.stage2(route8)
        head32 = self.head32(route13)
        up = F.interpolate(self.lateral(route13), scale_factor=2, mode="nearest")
        head16 = self.head16(torch.cat([up, route8], 1))
        return head32, head16
