"""hexfft_cpg."""
