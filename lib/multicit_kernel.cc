// placeholder: replaced by the kernel implementation
