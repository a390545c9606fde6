"""hexfft_bringup."""
