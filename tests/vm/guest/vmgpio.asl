/*
 * The VM tier's GPIO controller (tests/vm/vmcases.py, case gpio).
 *
 * An AMD GPIO block (_HID AMDI0030), which the kernel's built-in
 * pinctrl-amd driver binds. Its registers (one 32-bit word a pin, the
 * interrupt status and EOI words above them) are a page of guest RAM that
 * the kernel command line reserves (memmap=4K$0x20000000) and that the host
 * maps too (qemu's memory-backend-file on /dev/shm): the host sets the
 * input levels and reads the outputs there. Its interrupt is the ACPI SCI
 * (GSI 9, level, shared), which qemu raises on QMP system_powerdown once the
 * "button" module has enabled the power button event.
 *
 * The lines are named GPIO0 .. GPIO31 (device property gpio-line-names), so
 * that the shipped configuration's [[buttons.gpiod.line]] tables, which name
 * "GPIO17", "GPIO27", ..., find them unchanged.
 */
DefinitionBlock ("", "SSDT", 2, "LENSLT", "VMGPIO", 1)
{
    Scope (\_SB)
    {
        Device (VGPI)
        {
            Name (_HID, "AMDI0030")
            Name (_UID, 1)
            Method (_STA, 0)
            {
                Return (0x0F)
            }
            Name (_CRS, ResourceTemplate ()
            {
                Interrupt (ResourceConsumer, Level, ActiveHigh, Shared) { 9 }
                Memory32Fixed (ReadWrite, 0x20000000, 0x400)
            })
            Name (_DSD, Package ()
            {
                ToUUID ("daffd814-6eba-4d8c-8a91-bc9bbf4aa301"),
                Package ()
                {
                    Package ()
                    {
                        "gpio-line-names",
                        Package ()
                        {
                        "GPIO0",
                        "GPIO1",
                        "GPIO2",
                        "GPIO3",
                        "GPIO4",
                        "GPIO5",
                        "GPIO6",
                        "GPIO7",
                        "GPIO8",
                        "GPIO9",
                        "GPIO10",
                        "GPIO11",
                        "GPIO12",
                        "GPIO13",
                        "GPIO14",
                        "GPIO15",
                        "GPIO16",
                        "GPIO17",
                        "GPIO18",
                        "GPIO19",
                        "GPIO20",
                        "GPIO21",
                        "GPIO22",
                        "GPIO23",
                        "GPIO24",
                        "GPIO25",
                        "GPIO26",
                        "GPIO27",
                        "GPIO28",
                        "GPIO29",
                        "GPIO30",
                        "GPIO31"
                        }
                    }
                }
            })
        }
    }
}
