"""hexfft_interfaces: the contract every hexfft node speaks through."""
