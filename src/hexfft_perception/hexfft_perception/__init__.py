"""hexfft_perception."""
